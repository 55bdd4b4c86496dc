// The V2T-ICON model description shared by the LibTorch trainer and the Eigen engine.
//
// docs/v2t-icon-model.md fixes the network; this module holds what both sides must agree on to
// compute the same function from the same files: the architecture hyper-parameters, the exact
// set of weight tensors they imply, the `model.json` that records them next to the weights
// (encoder id, image layout, state bounds, weights size and sha256, training provenance), and
// the state normalisation the network reads and writes. Reading model.json validates every
// field, so that a model directory that loads is one the engine can run. model.json holds only
// the network; what is calibrated after training (the context gate, the gripper head) is
// calibration.json beside it (core/calibration/calibration.h).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "core/data/store.h"

namespace vicx::v2t {

inline constexpr char kModelFormat[] = "vicx-v2t-icon";
inline constexpr int kModelVersion = 1;
inline constexpr char kModelJson[] = "model.json";

// What the linear decoder's output is added to. kNone: the decoder gives the state (the
// paper's network). kRefMean: it gives the state's offset from the mean of the frame's valid
// reference states (normalised; nothing is added for a frame without references), so that the
// references anchor the prediction and the network learns corrections to them.
enum class DecoderAnchor { kNone, kRefMean };
const char* DecoderAnchorName(DecoderAnchor a);  // "none", "ref_mean"

struct Architecture {
  int hidden = 256;
  int heads = 8;
  int ref_layers = 4;
  int temp_layers = 4;
  int rounds = 3;
  int mlp_ratio = 4;
  int window = 25;   // the T trained with; the engine runs any 1..window
  int max_refs = 5;  // the N trained with; the engine runs any 0..max_refs
  int image_dim = 1280;
  int state_dim = 4;
  double rope_base = 10000.0;
  double ln_eps = 1e-5;
  DecoderAnchor decoder_anchor = DecoderAnchor::kNone;  // model.json: optional, default "none"
};

// hidden % heads == 0, even head_dim, every field within a sane range, state_dim == 4.
absl::Status ValidateArchitecture(const Architecture& arch);

// How an image vector is laid out: the encoder's patch grid, flattened row-major, then its
// global feature; grid_h * grid_w * patch_dim + global_dim == image_dim.
struct ImageLayout {
  int grid_h = 0, grid_w = 0, patch_dim = 0, global_dim = 0;
};

struct ModelMeta {
  Architecture arch;
  std::string encoder_id;  // EncoderId::ToString() of the encoder the model was trained on
  ImageLayout layout;
  StateBounds bounds;  // the store's 1st/99th percentile bounds, used to normalise states
  std::string training_json = "{}";  // the "training" object, as JSON text (trainer-defined)
  std::string git_revision;
  std::string weights_file = "model.safetensors";  // relative to the model directory
  uint64_t weights_size = 0;
  std::string weights_sha256;  // lower-case hex
};

// What ReadModelJson checks of a ModelMeta built in memory, except the weights record
// (file, size, sha256), which only a written model.json needs: architecture, a non-empty
// encoder id, the layout against image_dim, the bounds, and training_json being an object.
absl::Status ValidateModelMeta(const ModelMeta& meta);

// Reads and validates DIR/model.json (pass the file's path). Errors name the file and field. A
// model.json that still holds the context gate or the gripper head (written before they moved
// to calibration.json) is FAILED_PRECONDITION, saying how to convert the directory.
absl::StatusOr<ModelMeta> ReadModelJson(const std::string& path);
// The same from the file's text (`path` names it in errors).
absl::StatusOr<ModelMeta> DecodeModelJson(absl::string_view text, const std::string& path);

// Validates `meta` (weights record included) and writes it to `path` atomically.
absl::Status WriteModelJson(const std::string& path, const ModelMeta& meta);

// The exact tensors (name, shape) an architecture requires, in name order.
std::vector<std::pair<std::string, std::vector<int64_t>>> ExpectedTensors(const Architecture& arch);

// s = 2 (x - lo) / (hi - lo) - 1, per dimension.
std::array<float, kStateDim> NormalizeState(const StateBounds& bounds, const RobotState& x);
// x = lo + (s + 1) (hi - lo) / 2, per dimension.
RobotState DenormalizeState(const StateBounds& bounds, const std::array<float, kStateDim>& s);

}  // namespace vicx::v2t
