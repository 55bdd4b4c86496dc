// The pose encoder's training data: rollouts rendered in several arms, held in memory as the
// network's inputs (core/encoders/pose_cnn.h), and the batches drawn from them.
//
// `vicx collect --embodiment a,b,c` renders each rollout once per arm with identical states, so
// the frames of one (task, seed) at one step are exact cross-arm pairs: the same pose in
// different looks. A batch holds B such pairs; every second pair comes from the rollout of the
// one before it, a few steps away, so that each batch has hard negatives (nearly the same pose,
// in the same arm pair). Only the training arms may appear: `industrial` and family arms from
// the validation and test seed ranges are refused with the episode named.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/base/rng.h"
#include "core/data/dataset.h"

namespace vicx::train {

struct PairRollout {
  std::string key;                         // "<task>-s<seed>"
  std::vector<RobotState> states;          // per step (every kept frame), shared by all its arms
  std::vector<std::vector<int64_t>> rows;  // rows[arm][step]: row of that frame's input
};

struct PairData {
  std::vector<PairRollout> rollouts;  // only those rendered in two or more arms
  std::vector<float> inputs;          // [rows, 64 * 64]
  int64_t rows = 0;
  std::vector<std::string> arms;  // every arm seen, sorted
};

// Reads every episode of the datasets (each must have masks), keeping every `frame_stride`-th
// frame, on `threads` threads. Episodes of the same (task, seed) must agree on their states.
absl::StatusOr<PairData> LoadPairData(const std::vector<std::string>& dataset_dirs,
                                      int frame_stride, int threads);

struct PairBatch {
  int pairs = 0;
  std::vector<float> inputs;  // [2 * pairs, 64 * 64]: view a of pair i at 2i, view b at 2i + 1
  std::vector<float> hand;    // [2 * pairs, 3] hand xyz (m)
};

// Draws `pairs` cross-arm pairs; pairs 2j + 1 are 1..max_gap steps from pair 2j in its rollout.
void SamplePairs(const PairData& data, int pairs, int max_gap, Rng* rng, PairBatch* out);

}  // namespace vicx::train
