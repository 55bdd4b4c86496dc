// The re-ranking's scores on patch grids (its arm-mask scores: core/encoders/test/arm_mask_test.cc;
// the re-ranking itself on a store: core/translator/test/translator_test.cc).
#include "core/calibration/rerank.h"

#include <gtest/gtest.h>

#include <utility>
#include <vector>

namespace vicx::calib {
namespace {

TEST(CoverageSpill, IsTheQuerysCoverageBeyondTheReferenceGrownByOneCell) {
  // One patch row of two patches: sub-cells 2 x 4, patch (0, x) holds cells (0..1, 2x..2x+1).
  auto grid = [](std::vector<std::pair<int, float>> cells) {  // cell (r, c) as r * 4 + c
    std::vector<float> p(8, 0.f);
    for (const auto& [cell, v] : cells) {
      const int r = cell / 4, c = cell % 4;
      p[size_t((c / 2) * 4 + r * 2 + c % 2)] = v;
    }
    return p;
  };
  const std::vector<float> ref = grid({{0, 1}});  // cell (0, 0)
  EXPECT_EQ(CoverageSpill(ref, ref, 1, 2), 0.0);
  EXPECT_EQ(CoverageSpill(grid({{0, 1}, {1, 1}, {5, 1}}), ref, 1, 2), 0.0);  // within one cell
  // Cells (0, 2) and (1, 3) lie two and three columns off: 2 of the query's 3.
  EXPECT_DOUBLE_EQ(CoverageSpill(grid({{0, 1}, {2, 1}, {7, 1}}), ref, 1, 2), 2.0 / 3.0);
  // Fractions: the grown reference covers (0, 1) by 0.25, so 0.75 of the 1 there spills.
  EXPECT_DOUBLE_EQ(CoverageSpill(grid({{1, 1}}), grid({{0, 0.25f}}), 1, 2), 0.75);
  // Not symmetric: a query inside a bigger reference does not spill; the other way round it does.
  EXPECT_EQ(CoverageSpill(ref, grid({{0, 1}, {3, 1}}), 1, 2), 0.0);
  EXPECT_DOUBLE_EQ(CoverageSpill(grid({{0, 1}, {3, 1}}), ref, 1, 2), 0.5);
  EXPECT_EQ(CoverageSpill(grid({{0, -1}}), ref, 1, 2), 0.0);         // negatives count as 0
  EXPECT_DOUBLE_EQ(CoverageSpill(ref, grid({{0, -1}}), 1, 2), 1.0);  // nothing to lie within
  EXPECT_EQ(CoverageSpill(grid({}), ref, 1, 2), 0.0);                // an empty query
  EXPECT_EQ(CoverageSpill(ref, {1, 0, 0, 0}, 1, 2), 0.0);            // a grid of another length
  EXPECT_EQ(CoverageSpill(ref, ref, 0, 2), 0.0);
}

TEST(CoverageOverlap, IsTheSharedCoverageOverTheLesserOne) {
  const std::vector<float> arm = {1, 1, 0, 0}, inside = {1, 0, 0, 0}, apart = {0, 0, 1, 1};
  EXPECT_DOUBLE_EQ(CoverageOverlap(arm, inside), 1.0);  // the thinner wholly inside: 1
  EXPECT_DOUBLE_EQ(CoverageOverlap(inside, arm), 1.0);  // either way round
  EXPECT_DOUBLE_EQ(CoverageOverlap(arm, apart), 0.0);
  const std::vector<float> half = {0.5f, 0.25f, 0.25f, 0}, neg = {-1, 1, 0, 0};
  EXPECT_DOUBLE_EQ(CoverageOverlap(arm, half), 0.75);  // (0.5 + 0.25) / min(2, 1)
  EXPECT_DOUBLE_EQ(CoverageOverlap(neg, arm), 1.0);    // negatives count as 0
  EXPECT_EQ(CoverageOverlap(arm, {0, 0, 0, 0}), 0.0);
  EXPECT_EQ(CoverageOverlap({}, {}), 0.0);
}

}  // namespace
}  // namespace vicx::calib
