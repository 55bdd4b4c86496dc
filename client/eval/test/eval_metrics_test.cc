#include "client/eval/eval_metrics.h"

#include <gtest/gtest.h>

namespace vicx {
namespace {

TEST(EvalMetrics, MatchHandComputedCases) {
  // Successes at cycles 1 and 3, two failures, C = 10: SR 2/4, PPC (1 + 3 + 10 + 10) / 4.
  auto m = AggregateRuns({{true, 1}, {false, 0}, {true, 3}, {false, 7}}, 10);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->runs, 4);
  EXPECT_EQ(m->successes, 2);
  EXPECT_DOUBLE_EQ(m->success_rate, 0.5);
  EXPECT_DOUBLE_EQ(m->penalized_planning, 6.0);  // a failure counts C whatever cycles it reports
  // All first-cycle successes: PPC 1. All failures: PPC C, SR 0.
  EXPECT_DOUBLE_EQ(AggregateRuns({{true, 1}, {true, 1}}, 10)->penalized_planning, 1.0);
  auto fail = AggregateRuns({{false, 0}, {false, 0}, {false, 0}}, 5);
  EXPECT_DOUBLE_EQ(fail->success_rate, 0.0);
  EXPECT_DOUBLE_EQ(fail->penalized_planning, 5.0);
  // The union of two sets is the run-weighted mean, not the mean of the two PPCs.
  auto all = AggregateRuns({{true, 2}, {false, 0}, {false, 0}, {true, 1}}, 10);
  EXPECT_DOUBLE_EQ(all->penalized_planning, (2 + 10 + 10 + 1) / 4.0);
}

TEST(EvalMetrics, RefuseImpossibleRecords) {
  EXPECT_FALSE(AggregateRuns({}, 10).ok());
  EXPECT_FALSE(AggregateRuns({{true, 1}}, 0).ok());
  auto late = AggregateRuns({{true, 1}, {true, 11}}, 10);
  ASSERT_FALSE(late.ok());
  EXPECT_NE(late.status().message().find("runs[1]: succeeded at cycle 11"),
            absl::string_view::npos);
  EXPECT_FALSE(AggregateRuns({{true, 0}}, 10).ok());
}

}  // namespace
}  // namespace vicx
