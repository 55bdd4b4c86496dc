// The V2T-ICON training objective (the paper's loss, docs/v2t-icon-model.md).
//
// In normalised state space: the per-frame squared state error, plus small penalties on the
// predicted hand path's second difference (smoothness) and on its velocity error against the
// target, so that the tracked trajectory is smooth and moves at the demonstrated speed.
#pragma once

#include <torch/torch.h>

namespace vicx::train {

struct LossWeights {
  double smooth = 0.05;
  double velocity = 0.05;
};

// Scalars; `total` = state + smooth_weight * smooth + velocity_weight * vel.
struct LossTerms {
  torch::Tensor total, state, smooth, vel;
};

// pred, target: [B, T, 4] normalised states; the first 3 dims are the hand position. Each term
// is a mean over frames (of the squared norm summed over its dims), averaged over the batch;
// the smoothness term needs T >= 3 and the velocity term T >= 2 (they are 0 otherwise).
LossTerms V2tLoss(const torch::Tensor& pred, const torch::Tensor& target,
                  const LossWeights& weights = {});

}  // namespace vicx::train
