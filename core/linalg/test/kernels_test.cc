// The engine's kernels against double-precision references, on every kernel set this CPU has:
// linear layers on odd shapes (widths not a multiple of 16, a single row, more rows than one
// block), strided rows, both modes, and the columns past `out` left untouched; GELU over its
// range and every vector tail length.
#include "core/linalg/kernels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/base/rng.h"

namespace vicx::linalg {
namespace {

struct Case {
  int rows, in, out;
};

class KernelSetTest : public ::testing::TestWithParam<KernelSet> {
 protected:
  void SetUp() override {
    if (!KernelSetAvailable(GetParam())) GTEST_SKIP() << "this CPU lacks the kernel";
    SetKernelSet(GetParam());
  }
  void TearDown() override { SetKernelSet(KernelSet::kAuto); }
};

std::vector<float> Random(Rng* rng, size_t n) {
  std::vector<float> v(n);
  for (float& x : v) x = float(rng->Uniform(-1, 1));
  return v;
}

TEST_P(KernelSetTest, MatchesADoubleReference) {
  Rng rng(11);
  const Case cases[] = {{1, 1, 1},    {1, 128, 384}, {5, 7, 17},    {25, 128, 512},
                        {13, 33, 48}, {7, 3, 100},   {200, 20, 33}, {25, 1280, 16}};
  for (const Case& c : cases) {
    for (bool with_bias : {true, false}) {
      for (LinearMode mode : {LinearMode::kStore, LinearMode::kAccumulate}) {
        const int ldx = c.in + 3, ldy = c.out + 5;  // strided rows; the gaps must stay as they are
        const std::vector<float> w = Random(&rng, size_t(c.out) * size_t(c.in));
        const std::vector<float> b = Random(&rng, size_t(c.out));
        const std::vector<float> x = Random(&rng, size_t(c.rows) * size_t(ldx));
        std::vector<float> y = Random(&rng, size_t(c.rows) * size_t(ldy));
        const std::vector<float> y0 = y;
        const PackedLinear l =
            PackLinear(w.data(), c.in, with_bias ? b.data() : nullptr, c.out, c.in);
        ApplyLinear(l, x.data(), c.rows, ldx, y.data(), ldy, mode);
        double worst = 0;
        for (int r = 0; r < c.rows; ++r) {
          for (int o = 0; o < ldy; ++o) {
            const float got = y[size_t(r) * size_t(ldy) + size_t(o)];
            const float before = y0[size_t(r) * size_t(ldy) + size_t(o)];
            if (o >= c.out) {
              ASSERT_EQ(got, before) << "column " << o << " past out = " << c.out << " written";
              continue;
            }
            double want = with_bias ? b[size_t(o)] : 0.0;
            if (mode == LinearMode::kAccumulate) want += before;
            for (int k = 0; k < c.in; ++k) {
              want += double(x[size_t(r) * size_t(ldx) + size_t(k)]) *
                      double(w[size_t(o) * size_t(c.in) + size_t(k)]);
            }
            worst = std::max(worst, std::abs(got - want) / (1.0 + std::sqrt(double(c.in))));
          }
        }
        EXPECT_LT(worst, 1e-5) << c.rows << " x " << c.in << " -> " << c.out << " bias "
                               << with_bias << " accumulate " << (mode == LinearMode::kAccumulate);
      }
    }
  }
}

TEST_P(KernelSetTest, ZeroRowsWritesNothing) {
  const std::vector<float> w(6, 1.0f);
  const PackedLinear l = PackLinear(w.data(), 3, nullptr, 2, 3);
  std::vector<float> y(4, 7.0f);
  ApplyLinear(l, nullptr, 0, 3, y.data(), 2, LinearMode::kStore);
  EXPECT_EQ(y, std::vector<float>(4, 7.0f));
}

TEST_P(KernelSetTest, GeluMatchesTheExactFormula) {
  // A dense sweep over the range activations take, the tails, and every length's vector tail.
  std::vector<float> x;
  for (int i = -12000; i <= 12000; ++i) x.push_back(float(i) * 1e-3f);
  for (float v : {0.0f, -0.0f, 1e-30f, -1e-30f, 30.0f, -30.0f, 1e4f, -1e4f}) x.push_back(v);
  for (size_t n = 1; n <= 40; ++n) {
    std::vector<float> y(x.end() - ptrdiff_t(n), x.end());
    GeluInPlace(y.data(), y.size());
    for (size_t i = 0; i < n; ++i) ASSERT_TRUE(std::isfinite(y[i])) << "n " << n << " i " << i;
  }
  std::vector<float> y = x;
  GeluInPlace(y.data(), y.size());
  double worst = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    const double v = x[i], want = 0.5 * v * (1.0 + std::erf(v / std::sqrt(2.0)));
    worst = std::max(worst, std::abs(double(y[i]) - want) / std::max(1.0, std::abs(v) / 10));
  }
  EXPECT_LT(worst, 2e-6);
}

INSTANTIATE_TEST_SUITE_P(Kernels, KernelSetTest,
                         ::testing::Values(KernelSet::kAvx512, KernelSet::kAvx2, KernelSet::kEigen),
                         [](const auto& info) {
                           switch (info.param) {
                             case KernelSet::kAvx512:
                               return std::string("Avx512");
                             case KernelSet::kAvx2:
                               return std::string("Avx2");
                             default:
                               return std::string("Eigen");
                           }
                         });

TEST(KernelSetChoice, AutoPicksTheWidestAvailable) {
  SetKernelSet(KernelSet::kAuto);
  const std::string active = ActiveKernelSet();
  if (KernelSetAvailable(KernelSet::kAvx512)) {
    EXPECT_EQ(active, "avx512");
  } else if (KernelSetAvailable(KernelSet::kAvx2)) {
    EXPECT_EQ(active, "avx2-fma");
  } else {
    EXPECT_EQ(active, "eigen");
  }
  SetKernelSet(KernelSet::kEigen);
  EXPECT_STREQ(ActiveKernelSet(), "eigen");
  SetKernelSet(KernelSet::kAuto);
}

}  // namespace
}  // namespace vicx::linalg
