// The pose encoder's training data: rollouts rendered in several arms, held in memory as the
// network's inputs and targets (core/encoders/pose_cnn.h), and the batches drawn from them.
//
// `vicx collect --embodiment canonical,a,b` renders each rollout once per arm with identical
// states, so the frames of one (task, seed) at one step are exact cross-arm pairs: the same
// pose in different looks. Every arm's mask at that step is an input; the canonical arm's
// silhouette at that step is the target for all of them. Only training arms may appear:
// `industrial` and family arms from the validation and test seed ranges are refused with the
// episode named.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/base/rng.h"
#include "core/data/dataset.h"

namespace vicx::train {

struct PairRollout {
  std::string key;  // "<task>-s<seed>"
  // rows[arm][step]: the row of that frame. Arm 0 is canonical, whose rows also hold the
  // step's target.
  std::vector<std::vector<int64_t>> rows;
};

struct PairData {
  std::vector<PairRollout> rollouts;  // those rendered in canonical and at least one other arm
  std::vector<float> inputs;          // [rows, 64 * 64]
  std::vector<float> targets;         // [rows, 32 * 32], filled on canonical rows
  int64_t rows = 0;
  std::vector<std::string> arms;  // every arm seen, sorted
};

// Reads every episode of the datasets (each must have masks), keeping every `frame_stride`-th
// frame, on `threads` threads. Episodes of the same (task, seed) must agree on their states.
absl::StatusOr<PairData> LoadPairData(const std::vector<std::string>& dataset_dirs,
                                      int frame_stride, int threads);

struct PairBatch {
  int pairs = 0;
  std::vector<float> inputs;   // [2 * pairs, 64 * 64]: two arms of pair i at 2i and 2i + 1
  std::vector<float> targets;  // [2 * pairs, 32 * 32]: the canonical frame, for both
};

// Draws `pairs` (rollout, step) uniformly, each in two different arms.
void SamplePairs(const PairData& data, int pairs, Rng* rng, PairBatch* out);

}  // namespace vicx::train
