// The loss terms, the optimizers and the lr schedule against hand-computed values.
#include <gtest/gtest.h>

#include <cmath>

#include "client/model/train/loss.h"
#include "client/model/train/optim.h"
#include "client/model/train/schedule.h"

namespace vicx::train {
namespace {

TEST(LossTest, TermsMatchHandComputedValues) {
  // One window of T = 3 frames; only x moves in the prediction, the target is still.
  const torch::Tensor pred = torch::tensor({0.f, 0.f, 0.f, 0.5f,  //
                                            1.f, 0.f, 0.f, 0.5f,  //
                                            4.f, 0.f, 0.f, 0.5f})
                                 .view({1, 3, 4});
  const torch::Tensor target = torch::zeros({1, 3, 4});
  const LossTerms l = V2tLoss(pred, target);
  // state: mean over frames of |e|^2 = (0.25 + 1.25 + 16.25) / 3
  EXPECT_NEAR(l.state.item<double>(), (0.25 + 1.25 + 16.25) / 3, 1e-6);
  // smooth: one second difference, 4 - 2 * 1 + 0 = 2 -> 4
  EXPECT_NEAR(l.smooth.item<double>(), 4.0, 1e-6);
  // vel: velocities 1 and 3 against 0 -> (1 + 9) / 2
  EXPECT_NEAR(l.vel.item<double>(), 5.0, 1e-6);
  EXPECT_NEAR(l.total.item<double>(), 17.75 / 3 + 0.05 * 4 + 0.05 * 5, 1e-5);

  // Batch averaging, the gripper left out of the motion terms, and short windows.
  const torch::Tensor two = torch::cat({pred, torch::zeros({1, 3, 4})}, 0);
  const LossTerms l2 = V2tLoss(two, torch::zeros({2, 3, 4}));
  EXPECT_NEAR(l2.smooth.item<double>(), 2.0, 1e-6);
  EXPECT_NEAR(l2.vel.item<double>(), 2.5, 1e-6);
  const LossTerms one = V2tLoss(pred.slice(1, 0, 1), target.slice(1, 0, 1));
  EXPECT_EQ(one.smooth.item<double>(), 0.0);
  EXPECT_EQ(one.vel.item<double>(), 0.0);
  const torch::Tensor grip = torch::zeros({1, 3, 4});
  grip.select(2, 3).copy_(torch::tensor({0.f, 1.f, 0.f}));
  EXPECT_EQ(V2tLoss(grip, torch::zeros({1, 3, 4})).smooth.item<double>(), 0.0);
}

TEST(MuonTest, OrthogonalisedUpdateHasSingularValuesNearOne) {
  torch::manual_seed(1);
  for (auto shape :
       {std::vector<int64_t>{32, 16}, std::vector<int64_t>{16, 48}, std::vector<int64_t>{24, 24}}) {
    const torch::Tensor g = torch::randn(shape) * 3;
    const torch::Tensor o = NewtonSchulz(g, 5);
    ASSERT_EQ(o.sizes(), g.sizes());
    const torch::Tensor s = torch::linalg::svdvals(o, c10::nullopt);
    // The quintic trades exactness for speed: it lands in about [0.68, 1.13], not on 1.
    EXPECT_GT(s.min().item<double>(), 0.65) << shape[0] << "x" << shape[1];
    EXPECT_LT(s.max().item<double>(), 1.3) << shape[0] << "x" << shape[1];
  }
}

TEST(MuonTest, OneStepDecreasesAQuadratic) {
  torch::manual_seed(2);
  const torch::Tensor target = torch::randn({8, 6});
  torch::Tensor w = torch::randn({8, 6}).requires_grad_(true);
  Muon muon({{"w", w}}, MuonOptions{});
  auto loss = [&] { return (w - target).square().sum(); };
  const double before = loss().item<double>();
  loss().backward();
  muon.Step(0.05);
  EXPECT_LT(loss().item<double>(), before);
  // A parameter without a gradient is left alone.
  torch::Tensor idle = torch::randn({4, 4}).requires_grad_(true);
  const torch::Tensor copy = idle.detach().clone();
  Muon idle_muon({{"idle", idle}}, MuonOptions{});
  idle_muon.Step(0.05);
  EXPECT_TRUE(torch::equal(idle.detach(), copy));
}

TEST(AdamWTest, TwoStepsMatchHandComputedValues) {
  const double lr = 0.1, wd = 0.01, b1 = 0.9, b2 = 0.999, eps = 1e-8;
  torch::Tensor p = torch::tensor({1.0f, -2.0f}).requires_grad_(true);
  AdamW opt({{"p", p}}, AdamWOptions{b1, b2, eps, wd});
  const double g[2][2] = {{0.5, 0.1}, {-0.2, 0.3}};
  double x[2] = {1.0, -2.0}, m[2] = {0, 0}, v[2] = {0, 0};
  for (int t = 1; t <= 2; ++t) {
    p.mutable_grad() = torch::tensor({float(g[t - 1][0]), float(g[t - 1][1])});
    opt.Step(lr);
    for (int i = 0; i < 2; ++i) {
      m[i] = b1 * m[i] + (1 - b1) * g[t - 1][i];
      v[i] = b2 * v[i] + (1 - b2) * g[t - 1][i] * g[t - 1][i];
      const double mhat = m[i] / (1 - std::pow(b1, t)), vhat = v[i] / (1 - std::pow(b2, t));
      x[i] = x[i] * (1 - lr * wd) - lr * mhat / (std::sqrt(vhat) + eps);
      EXPECT_NEAR(p[i].item<double>(), x[i], 1e-6) << "step " << t << " element " << i;
    }
  }
}

TEST(ClipTest, ScalesToTheMaximumNorm) {
  torch::Tensor a = torch::zeros({2}).requires_grad_(true);
  torch::Tensor b = torch::zeros({1}).requires_grad_(true);
  a.mutable_grad() = torch::tensor({3.f, 0.f});
  b.mutable_grad() = torch::tensor({4.f});
  EXPECT_NEAR(ClipGradNorm({a, b}, 1.0), 5.0, 1e-9);
  EXPECT_NEAR(a.grad()[0].item<double>(), 0.6, 1e-5);
  EXPECT_NEAR(b.grad()[0].item<double>(), 0.8, 1e-5);
  EXPECT_NEAR(ClipGradNorm({a, b}, 10.0), 1.0, 1e-5);  // under the cap: unchanged
  EXPECT_NEAR(b.grad()[0].item<double>(), 0.8, 1e-5);
}

TEST(ScheduleTest, WarmupThenCosineToATenth) {
  const LrSchedule s{1e-3, 100, 0.1, 0.1};
  EXPECT_EQ(s.warmup_steps(), 10);
  EXPECT_NEAR(s.At(0), 1e-4, 1e-12);
  EXPECT_NEAR(s.At(4), 5e-4, 1e-12);
  EXPECT_NEAR(s.At(9), 1e-3, 1e-12);   // last warmup step reaches the peak
  EXPECT_NEAR(s.At(10), 1e-3, 1e-12);  // cosine starts at the peak
  EXPECT_NEAR(s.At(55), 0.55e-3, 1e-12);
  EXPECT_NEAR(s.At(100), 1e-4, 1e-12);
  EXPECT_GT(s.At(99), 1e-4);
  const LrSchedule none{1e-3, 10, 0.0, 0.1};
  EXPECT_NEAR(none.At(0), 1e-3, 1e-12);
}

}  // namespace
}  // namespace vicx::train
