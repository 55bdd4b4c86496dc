#include "client/model/train/loss.h"

namespace vicx::train {

LossTerms V2tLoss(const torch::Tensor& pred, const torch::Tensor& target, const LossWeights& w) {
  LossTerms l;
  const int64_t t = pred.size(1);
  l.state = (pred - target).square().sum(-1).mean();
  const torch::Tensor p = pred.narrow(-1, 0, 3), x = target.narrow(-1, 0, 3);
  if (t >= 3) {
    const torch::Tensor acc = p.slice(1, 2) - 2 * p.slice(1, 1, t - 1) + p.slice(1, 0, t - 2);
    l.smooth = acc.square().sum(-1).mean();
  } else {
    l.smooth = torch::zeros({}, pred.options());
  }
  if (t >= 2) {
    const torch::Tensor dv =
        (p.slice(1, 1) - p.slice(1, 0, t - 1)) - (x.slice(1, 1) - x.slice(1, 0, t - 1));
    l.vel = dv.square().sum(-1).mean();
  } else {
    l.vel = torch::zeros({}, pred.options());
  }
  l.total = l.state + w.smooth * l.smooth + w.velocity * l.vel;
  return l;
}

}  // namespace vicx::train
