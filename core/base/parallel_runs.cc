#include "core/base/parallel_runs.h"

#include <algorithm>
#include <system_error>
#include <thread>
#include <vector>

namespace vicx {

absl::Status ParallelRuns(size_t n, int threads, const std::function<absl::Status(size_t)>& fn,
                          size_t* failed) {
  if (n == 0) return absl::OkStatus();
  const size_t runs = std::clamp<size_t>(size_t(std::max(threads, 1)), 1, n);
  std::vector<size_t> failed_at(runs, n);
  std::vector<absl::Status> status(runs);
  auto run = [&](size_t r) {
    for (size_t i = n * r / runs, end = n * (r + 1) / runs; i < end; ++i) {
      absl::Status st = fn(i);
      if (!st.ok()) {
        failed_at[r] = i;
        status[r] = std::move(st);
        return;
      }
    }
  };
  {
    std::vector<std::jthread> workers;
    for (size_t r = 1; r < runs; ++r) {
      try {
        workers.emplace_back(run, r);
      } catch (const std::system_error&) {
        run(r);
      }
    }
    run(0);
  }
  for (size_t r = 0; r < runs; ++r) {
    if (!status[r].ok()) {
      if (failed != nullptr) *failed = failed_at[r];
      return status[r];
    }
  }
  return absl::OkStatus();
}

}  // namespace vicx
