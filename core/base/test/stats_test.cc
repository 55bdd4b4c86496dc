// Quantiles against hand-computed values.
#include "core/base/stats.h"

#include <gtest/gtest.h>

namespace vicx {
namespace {

TEST(LinearQuantile, InterpolatesBetweenTheClosestRanks) {
  EXPECT_EQ(LinearQuantile({}, 0.5), 0.0);
  EXPECT_EQ(LinearQuantile({7.0}, 0.9), 7.0);
  const std::vector<double> v = {4.0, 1.0, 3.0, 2.0, 5.0};  // unsorted on purpose
  EXPECT_DOUBLE_EQ(LinearQuantile(v, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(LinearQuantile(v, 0.5), 3.0);
  EXPECT_DOUBLE_EQ(LinearQuantile(v, 1.0), 5.0);
  EXPECT_DOUBLE_EQ(LinearQuantile(v, 0.125), 1.5);  // position 0.5 between 1 and 2
  EXPECT_DOUBLE_EQ(LinearQuantile(v, 0.95), 4.8);   // position 3.8
  EXPECT_DOUBLE_EQ(SortedLinearQuantile({1.0, 2.0, 3.0, 4.0, 5.0}, 0.95), 4.8);
  EXPECT_DOUBLE_EQ(LinearQuantile(v, 2.0), 5.0);  // clamped
}

}  // namespace
}  // namespace vicx
