// A tiny but real serving bundle for the server's tests and the Python wire test: synthetic
// arm-only videos (a red arm drawn from a fixed base to a moving hand), a reference store of
// their frames encoded with the real silhouette encoder, and a small random V2T-ICON model in
// the store's layout, all written to disk the way vicx index / vicx-train write them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/image/image.h"

namespace vicx::server::testing {

inline constexpr int kTinyEpisodes = 6;
inline constexpr int kTinyFrames = 30;

struct TinyBundle {
  std::string model_dir, store_dir;
  std::vector<std::string> episode_ids;    // "ep0".. (tasks alternate reach / drawer-open)
  std::vector<std::vector<Image>> videos;  // per episode, the frames the store holds
};

// One arm-only frame (RGB, `size` x `size`): episode e's hand at frame f of `frames`.
Image TinyArmFrame(int episode, int frame, int frames, int size = 64);

// Writes ROOT/store and ROOT/model (ROOT is created). `model_seed` picks the weights,
// `encoder` the store's encoder (one that reads masks stores the frames' own: they are lit).
absl::StatusOr<TinyBundle> MakeTinyBundle(const std::string& root, uint32_t model_seed = 3,
                                          const std::string& encoder = "silhouette");

// (Re)writes a model directory for the store at `store_dir` with weights from `seed`.
absl::Status WriteTinyModel(const std::string& model_dir, const std::string& store_dir,
                            uint32_t seed);

}  // namespace vicx::server::testing
