// The V2T-ICON inference engine: model directory -> normalised robot states, on the CPU.
//
// This is the network of docs/v2t-icon-model.md written out with Eigen (no LibTorch), so that
// the server runs trained models without the trainer's dependencies. It uses the structure the
// doc's attention mask gives: references never read the query, so each window's reference
// tokens go through the reference blocks once and every round only re-runs the query token
// against their cached keys and values. Frames and windows of a batch are stacked so that the
// projections and MLPs are large matrix products, run on weights packed once at load by the
// vector kernels of core/linalg/kernels.h (AVX-512 or AVX2 chosen at run time, Eigen elsewhere).
// Forward is const and keeps no state, so one Engine may serve several threads at once.
//
// Callers split long videos with WindowSpans, run the windows (any length 1..window, any number
// of reference slots 0..max_refs) and join the outputs with BlendWindows; states in and out are
// normalised with the model's bounds (NormalizeState / DenormalizeState in model.h).
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/safetensors.h"
#include "core/v2t/model.h"

namespace vicx::v2t {

namespace internal {
struct EngineWeights;  // defined in engine.cc
}  // namespace internal

// One window of T frames with N reference slots per frame.
struct Window {
  int frames = 0, slots = 0;
  std::vector<float> query;      // [T x image_dim]
  std::vector<float> ref_image;  // [T x N x image_dim]
  std::vector<float> ref_state;  // [T x N x 4], normalised states
  std::vector<int> num_valid;    // [T], each 0..N; slots j >= num_valid[t] are ignored
};

class Engine {
 public:
  // Loads DIR/model.json and the weights file it names, checking the file's size and sha256
  // against model.json and the exact tensor set and shapes. If `expected_encoder_id` is
  // non-empty and differs from the model's encoder, fails with FailedPrecondition.
  static absl::StatusOr<std::unique_ptr<Engine>> Load(const std::string& model_dir,
                                                      const std::string& expected_encoder_id = "");
  // Same checks of `meta` and `tensors` (the weights fields of `meta` are not used).
  static absl::StatusOr<std::unique_ptr<Engine>> FromTensors(
      const ModelMeta& meta, const std::vector<NamedTensor>& tensors);
  ~Engine();

  const ModelMeta& meta() const { return meta_; }

  // Runs every window of `batch`; (*out)[i] is window i's normalised states [frames x 4].
  // Validates each window first (frames 1..window, slots 0..max_refs, array sizes, num_valid).
  absl::Status Forward(const std::vector<Window>& batch,
                       std::vector<std::vector<float>>* out) const;

 private:
  Engine(ModelMeta meta, std::unique_ptr<const internal::EngineWeights> w);

  ModelMeta meta_;
  std::unique_ptr<const internal::EngineWeights> w_;
};

// Windows of length `window` starting every window - overlap frames, the last one aligned to
// the end; a video of at most `window` frames is one window. Returns (start, length) pairs in
// order of start; empty if num_frames < 1 or window < 1. Overlap is clamped to 0..window-1.
std::vector<std::pair<int, int>> WindowSpans(int num_frames, int window, int overlap);

// Joins per-window outputs ([length x 4] each, aligned with `spans` as WindowSpans returns
// them) into [num_frames x 4]. Where windows overlap, each one's weight ramps linearly across
// the overlap and the weights at every frame sum to 1. Frames no span covers are zero.
std::vector<float> BlendWindows(int num_frames, const std::vector<std::pair<int, int>>& spans,
                                const std::vector<std::vector<float>>& outputs);

// RoPE as the doc fixes it, applied in place to one head's vector of `head_dim` (even) values:
// (v_i, v_{i+hd/2}) rotated by theta_i = pos * rope_base^(-2i/hd). Exposed for tests.
void RopeRotate(float* v, int head_dim, int pos, double rope_base);

}  // namespace vicx::v2t
