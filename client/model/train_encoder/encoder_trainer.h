// The pose encoder's training run (`vicx-train-encoder`): cross-arm datasets in, the frozen
// weights file out (core/encoders/pose_cnn.h).
//
// The loss makes the global feature's cosine ranking follow the distance between hands, across
// arms: over the 2B frames of a batch, each frame's softmax over the others (cosine / tau) is
// pulled toward a target that weighs every other frame by exp(-d^2 / 2 sigma^2), d the distance
// between their hands. The frame's own pair (same state, other arm, d = 0) weighs most; frames a
// few steps away in the same rollout are the hard negatives. A second term makes the two views'
// patch maps agree (mean squared difference over the batch's patch variance), so that
// V2T-ICON's image tokens, not only retrieval, see the pose rather than the arm.
//
// A run lives in its --out directory: `checkpoint.pt` (atomically, every --checkpoint-every
// steps and at the end), `loss.csv`, and when done `encoder.safetensors` + `encoder.json`.
// Rerunning the same command resumes; a checkpoint of a run defined otherwise is refused,
// naming the flag. Batches are drawn from a generator seeded by (--seed, step), so a resumed
// run draws what an uninterrupted one would.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace vicx::train {

inline constexpr char kEncoderWeightsFile[] = "encoder.safetensors";
inline constexpr char kEncoderJson[] = "encoder.json";

struct EncoderTrainConfig {
  std::vector<std::string> data;  // datasets collected with several arms and masks
  std::string out;
  int frame_stride = 2;  // every n-th frame of an episode
  int pairs = 64;        // cross-arm pairs per step (2 frames each)
  int max_gap = 6;       // steps between a pair and its hard negative
  int64_t steps = 3000;
  double lr = 2e-3;
  double weight_decay = 1e-4;
  double tau = 0.07;          // cosine temperature
  double sigma = 0.01;        // m: the hand distance at which a frame's target weight is e^-1/2
  double patch_weight = 0.5;  // weight of the patch-agreement term
  uint64_t seed = 1;
  int threads = 2;
  int log_every = 50;
  int checkpoint_every = 250;
  int64_t stop_after = -1;  // stop after this many steps in this invocation (-1: no)
};

absl::Status ValidateEncoderTrainConfig(const EncoderTrainConfig& c);

struct EncoderTrainSummary {
  int64_t step = 0;
  bool complete = false;
  double final_loss = 0;
  double seconds = 0;
};

absl::StatusOr<EncoderTrainSummary> RunEncoderTraining(const EncoderTrainConfig& c);

}  // namespace vicx::train
