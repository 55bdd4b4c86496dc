// The V2T-ICON model description shared by the LibTorch trainer and the Eigen engine.
//
// docs/v2t-icon-model.md fixes the network; this module holds what both sides must agree on to
// compute the same function from the same files: the architecture hyper-parameters, the exact
// set of weight tensors they imply, the `model.json` that records them next to the weights
// (encoder id, image layout, state bounds, weights size and sha256, training provenance), and
// the state normalisation the network reads and writes. Reading model.json validates every
// field, so that a model directory that loads is one the engine can run.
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
#include "core/v2t/gripper_head.h"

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

// How far the network's output is trusted over its references' mean state, by how similar a
// frame's references are to it (model.json "context_gate", optional; absent: always trusted).
// The network learned its corrections on the training embodiment, where every query has close
// references; a frame whose references are far less similar than that is outside what it
// learned (another arm, another camera), and there its corrections are extrapolation. The gate
// blends the two per frame: state = kNN + w (network - kNN), with w rising linearly from 0 at
// `zero_similarity` to 1 at `full_similarity` of the frame's mean reference similarity (cosine).
// `vicx calibrate-gate` sets both from percentiles of a training-embodiment validation set.
//
// The frames the gate hands wholly to their references (mean similarity at or below
// `zero_similarity`) also get other references when `rerank_candidates` > 0: of that many nearest
// by cosine, the ones whose patch grids (coverages) overlap the frame's best, by the overlap
// coefficient |A n B| / min(|A|, |B|). When two arms are in the same pose, the thinner
// silhouette lies inside the thicker one; cosine ranks by shared coverage instead, and on a
// thicker arm it prefers red-arm references nearer the camera, which look bigger (issue 4: a
// median 33 mm too near on the industrial arm). Frames the network's output reaches at all keep
// their nearest references, so what the network reads and how it is weighted do not change.
//
// `rerank_spill_weight` > 0 subtracts that many times the frame's spill from the overlap: the
// share of the frame's coverage lying outside the reference's coverage grown by one cell. A
// reference in the same pose as a thicker arm lies inside it and is within a cell of all of it;
// one farther from the camera (smaller) also lies inside it, which the overlap alone cannot
// tell, but the frame's arm reaches beyond it. The spill reads the patch grid as the silhouette
// encoder lays it out (2 x 2 coverage sub-cells per patch), so it needs patch_dim 4.
//
// `rerank_mask_grow` > 0 scores overlap and spill on arm masks instead (core/encoders/arm_mask.h), for
// stores that keep them and frames translated from images: a pixel a cell at 224 px against
// the patch grid's 7, the reference grown by this many cells for the spill. A farther reference
// is a few pixels smaller, less than a patch cell, so the patch grid often cannot tell it from
// the same pose. Stores or frames without masks fall back to the patch grids.
struct ContextGate {
  bool enabled = false;
  double zero_similarity = 0;      // at or below: the references' mean state
  double full_similarity = 1;      // at or above: the network's output
  std::string calibration;         // how the two were chosen, for people (free text)
  int rerank_candidates = 0;       // 0: no re-ranking
  double rerank_spill_weight = 0;  // 0: the overlap alone
  int rerank_mask_grow = 0;        // 0: score on the patch grids
};

inline constexpr int kMaxRerankCandidates = 1024;
inline constexpr double kMaxRerankSpillWeight = 10;
inline constexpr int kMaxRerankMaskGrow = 64;

// -1 <= zero_similarity < full_similarity <= 1, 0 <= rerank_candidates <= kMaxRerankCandidates
// 0 <= rerank_spill_weight <= kMaxRerankSpillWeight and 0 <= rerank_mask_grow <=
// kMaxRerankMaskGrow when enabled.
absl::Status ValidateContextGate(const ContextGate& gate);
// A non-zero rerank_spill_weight needs the silhouette encoder's 4-D patches (2 x 2 sub-cells).
absl::Status ValidateSpillLayout(const ContextGate& gate, const ImageLayout& layout);
// w in [0, 1] for a frame's mean reference similarity; 1 when the gate is off.
double ContextGateWeight(const ContextGate& gate, double similarity);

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
  ContextGate gate;
  GripperHead gripper;  // model.json "gripper_head", optional (see v2t/gripper_head.h)
};

// The model's short identity in server info, metrics and run logs: the first 16 hex digits of
// the weights' sha256, or, for a model with a context gate or a gripper head (which change its
// outputs), of the sha256 of the weights' sha256, the gate's thresholds and the head's values.
std::string ModelId(const ModelMeta& meta);

// What ReadModelJson checks of a ModelMeta built in memory, except the weights record
// (file, size, sha256), which only a written model.json needs: architecture, a non-empty
// encoder id, the layout against image_dim, the bounds, and training_json being an object.
absl::Status ValidateModelMeta(const ModelMeta& meta);

// Reads and validates DIR/model.json (pass the file's path). Errors name the file and field.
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
