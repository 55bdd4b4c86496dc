// ParallelRuns: every item once at any thread count, and the error a plain loop would stop at.
#include "core/base/parallel_runs.h"

#include <gtest/gtest.h>

#include <atomic>
#include <set>
#include <vector>

#include "absl/strings/str_cat.h"

namespace vicx {
namespace {

TEST(ParallelRunsTest, VisitsEveryItemOnceAtAnyThreadCount) {
  for (size_t n : {size_t(0), size_t(1), size_t(7), size_t(100)}) {
    for (int threads : {-1, 0, 1, 2, 3, 5, 200}) {
      std::vector<std::atomic<int>> seen(n);
      ASSERT_TRUE(ParallelRuns(n, threads, [&](size_t i) {
                    seen[i].fetch_add(1);
                    return absl::OkStatus();
                  }).ok());
      for (size_t i = 0; i < n; ++i) {
        EXPECT_EQ(seen[i].load(), 1) << "n " << n << " threads " << threads << " item " << i;
      }
    }
  }
}

TEST(ParallelRunsTest, ReportsTheLowestFailingItem) {
  // Items 13, 40 and 77 fail; on 4 threads they fall in three different runs.
  const std::set<size_t> bad = {13, 40, 77};
  for (int threads : {1, 2, 4, 8}) {
    size_t failed = 0;
    const absl::Status st = ParallelRuns(
        100, threads,
        [&](size_t i) {
          return bad.count(i) ? absl::InvalidArgumentError(absl::StrCat("item ", i))
                              : absl::OkStatus();
        },
        &failed);
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << threads;
    EXPECT_EQ(st.message(), "item 13") << threads;
    EXPECT_EQ(failed, 13u) << threads;
  }
}

TEST(ParallelRunsTest, ARunStopsAtItsFirstError) {
  std::atomic<int> calls{0};
  const absl::Status st = ParallelRuns(10, 1, [&](size_t i) {
    calls.fetch_add(1);
    return i == 2 ? absl::InternalError("two") : absl::OkStatus();
  });
  EXPECT_EQ(st.message(), "two");
  EXPECT_EQ(calls.load(), 3);
}

}  // namespace
}  // namespace vicx
