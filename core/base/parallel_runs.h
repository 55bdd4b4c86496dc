// Splitting one request's per-item work (decoding, encoding its frames) over a few threads.
//
// The items are cut into `threads` contiguous runs, one per thread, the first on the caller's.
// Each run stops at its first error. Because the runs are contiguous and in order, the lowest
// failing run's first error is the error a plain loop would have stopped at, so callers report
// the same item whatever the thread count. A thread that cannot be started (a process at its
// limit) is not an error: its run goes on the caller's thread.
#pragma once

#include <cstddef>
#include <functional>

#include "absl/status/status.h"

namespace vicx {

// Calls fn(i) for every i in [0, n) in at most `threads` runs at once (threads <= 1: a plain
// loop). On error returns it, and sets *failed (when given) to the item it came from.
absl::Status ParallelRuns(size_t n, int threads, const std::function<absl::Status(size_t)>& fn,
                          size_t* failed = nullptr);

}  // namespace vicx
