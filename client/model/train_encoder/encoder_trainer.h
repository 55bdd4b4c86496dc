// The pose encoder's training run (`vicx-train-encoder`): cross-arm datasets in, the frozen
// weights file out (core/encoders/pose_cnn.h).
//
// The loss is the binary cross-entropy between the network's output and the canonical arm's
// silhouette coverage at the same step, for the frames of every arm of a rollout, canonical
// included (for which the network learns what of the mask the arm-only frame shows).
//
// A run lives in its --out directory, which it locks: `checkpoint.pt` (atomically, every
// --checkpoint-every steps and at the end), `loss.csv`, and when done `encoder.safetensors` +
// `encoder.json`. Rerunning the same command resumes; a checkpoint of a run defined otherwise is
// refused, naming the flag. Batches are drawn from a generator seeded by (--seed, step), so a
// resumed run draws what an uninterrupted one would.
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
  int pairs = 64;        // (rollout, step) pairs per step, each in 2 arms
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
