// The sharded reference store: (arm-only image features, robot state) pairs for retrieval.
//
// A store is a directory:
//   S/manifest.json      format, encoder id, feature dim and dtype, state normalisation bounds,
//                        the episode table (id, task, embodiment) and the shard list with entry
//                        counts, sizes and sha256
//   S/shard-NNNNN.bin    header, then features [n x dim] (fp32 or fp16, L2-normalised),
//                        patch features [n x patch_dim] (same dtype; the encoder's patch grid,
//                        flattened, which V2T-ICON reads as reference image tokens),
//                        states [n x 4] fp32, episode index [n] u32, frame index [n] u32
//   S/masks-NNNNN.bin    (optional, when the manifest has `arm_mask`) header, then each entry's
//                        arm mask (core/encoders/arm_mask.h) on the store's mask grid, bit-packed
// Shards are memory-mapped at load and checked against the manifest. Adding reference data
// (`vicx index add`) writes one more shard and a new manifest, never touching existing shards.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/data/dataset.h"

namespace vicx {

inline constexpr char kStoreFormat[] = "vicx-store";
inline constexpr int kStoreVersion = 2;

enum class FeatureDtype { kF32, kF16 };

struct StoreEpisode {
  std::string id, task, embodiment;
};

// Per-dimension state bounds used to normalise states to [-1, 1] (percentiles of the pool).
struct StateBounds {
  std::array<float, kStateDim> lo{}, hi{};
};

// One shard's contents as written by the builder (in memory, before it becomes a file).
struct ShardData {
  int dim = 0;
  int patch_dim = 0;
  std::vector<float> features;    // [n x dim], L2-normalised
  std::vector<float> patches;     // [n x patch_dim]
  std::vector<float> states;      // [n x 4]
  std::vector<uint32_t> episode;  // index into the store's episode table
  std::vector<uint32_t> frame;
  // Arm masks (core/encoders/arm_mask.h), [n x ArmMaskWords(mask_width, mask_height)]; a 0 x 0 grid
  // and none for a store that keeps no masks.
  int mask_width = 0, mask_height = 0;
  std::vector<uint64_t> masks;
  size_t size() const { return episode.size(); }
};

struct SearchFilter {
  std::vector<std::string> exclude_episodes;  // episode ids never returned
  std::vector<std::string> tasks;             // if non-empty, only these tasks
  std::vector<std::string> embodiments;       // if non-empty, only these embodiments
};

struct Hit {
  uint32_t shard = 0;
  uint32_t row = 0;
  float score = 0;  // cosine similarity
};

class ReferenceStore {
 public:
  // Opens and verifies a store (sha256 of every shard when `verify_checksums`).
  static absl::StatusOr<std::unique_ptr<ReferenceStore>> Open(const std::string& dir,
                                                              bool verify_checksums = true);
  ~ReferenceStore();

  // The store's identity in server info, metrics, run logs and model calibrations: the first 16
  // hex digits of its manifest's sha256 (the manifest records every shard's sha256).
  const std::string& id() const { return id_; }
  const std::string& encoder_id() const { return encoder_id_; }
  int dim() const { return dim_; }
  // Length of an entry's flattened patch grid (grid_h * grid_w * patch_dim).
  int patch_dim() const { return patch_dim_; }
  // Length of the model image vector: patches then the global feature (docs/v2t-icon-model.md).
  int image_dim() const { return patch_dim_ + dim_; }
  FeatureDtype dtype() const { return dtype_; }
  // Non-zero for training-augmentation stores: frames were encoded with the arm grown (> 0) or
  // shrunk (< 0) by this many pixels (MorphArm). Reference stores for serving have 0.
  int arm_morph() const { return arm_morph_; }
  // The grid of the entries' arm masks; 0 x 0 when the store keeps none (built without them).
  int mask_width() const { return mask_width_; }
  int mask_height() const { return mask_height_; }
  int64_t size() const { return total_; }
  int num_shards() const { return int(shards_.size()); }
  int64_t shard_size(int s) const;
  const StateBounds& bounds() const { return bounds_; }
  const std::vector<StoreEpisode>& episodes() const { return episodes_; }

  // Top-k by cosine similarity for each of `nq` queries ([nq x dim], L2-normalised), shards
  // searched in parallel on up to `threads` threads and merged; ties broken by (shard, row) so
  // results are deterministic. Fewer than k hits when the filter leaves fewer entries.
  absl::Status Search(const float* queries, int nq, int k, const SearchFilter& filter,
                      std::vector<std::vector<Hit>>* out, int threads = 2) const;

  RobotState state(const Hit& h) const;
  const StoreEpisode& episode(const Hit& h) const;
  uint32_t frame(const Hit& h) const;
  // The stored (L2-normalised) feature of an entry, as fp32.
  void feature(const Hit& h, float* out) const;
  // The entry's flattened patch grid [patch_dim()], as fp32.
  void patches(const Hit& h, float* out) const;
  // The entry's model image vector [image_dim()]: its patch features, then its global feature.
  void image_vector(const Hit& h, float* out) const;
  // The entry's arm mask bits (ArmMaskWords of the store's mask grid); empty when the store
  // keeps no masks.
  absl::Span<const uint64_t> mask(const Hit& h) const;
  // Index of the entry's episode in episodes().
  uint32_t episode_index(const Hit& h) const;

 private:
  struct Shard;
  ReferenceStore() = default;
  std::vector<uint8_t> Allowed(int shard, const SearchFilter& f) const;  // per row: passes?

  std::string dir_, id_, encoder_id_;
  int dim_ = 0, patch_dim_ = 0, arm_morph_ = 0, mask_width_ = 0, mask_height_ = 0;
  FeatureDtype dtype_ = FeatureDtype::kF32;
  int64_t total_ = 0;
  StateBounds bounds_;
  std::vector<StoreEpisode> episodes_;
  std::vector<std::unique_ptr<Shard>> shards_;
};

// How references are found, with ReferenceStore::Search's semantics and arguments (queries
// [nq x dim], k, filter, out, threads). Empty: the store's exact search. A server may plug in an
// approximate index over the same store (core/ann's AnnIndex::Search).
using SearchFn =
    std::function<absl::Status(const float* queries, int nq, int k, const SearchFilter& filter,
                               std::vector<std::vector<Hit>>* out, int threads)>;

struct StoreWriteOptions {
  FeatureDtype dtype = FeatureDtype::kF32;
  int arm_morph = 0;  // pixels the arm was grown (> 0) or shrunk (< 0) before encoding
};

// Writes a new store directory atomically (built in DIR.tmp-PID, renamed into place; fails if
// DIR exists). The state bounds are the 1st/99th percentiles of all the shards' states.
absl::Status WriteStore(const std::string& dir, const std::string& encoder_id,
                        const std::vector<StoreEpisode>& episodes,
                        const std::vector<ShardData>& shards, const StoreWriteOptions& options);

// Appends one shard (whose episode indices refer to `store.episodes()` followed by
// `new_episodes`) and rewrites the manifest atomically. Existing shards are not touched, and
// the state bounds stay those of the first build: models trained on the store normalise with
// them.
absl::Status AppendShard(const std::string& dir, const std::vector<StoreEpisode>& new_episodes,
                         const ShardData& shard);

// Percentile state bounds (1st and 99th) of the given states.
StateBounds PercentileBounds(const std::vector<float>& states);

const char* DtypeName(FeatureDtype d);
absl::StatusOr<FeatureDtype> ParseDtype(const std::string& s);

}  // namespace vicx
