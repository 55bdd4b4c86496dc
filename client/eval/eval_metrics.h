// The paper's closed-loop metrics (Appendix B.2) over a set of runs of one task and setting:
// success rate SR = mean y_m, and penalized planning count PPC = mean c~_m, where c~_m is the
// first successful planning cycle c_m of a successful run and the full budget C of a failed one.
#pragma once

#include <vector>

#include "absl/status/statusor.h"

namespace vicx {

struct RunOutcome {
  bool success = false;
  int cycles = 0;  // successful runs: the first planning cycle that succeeded, 1..C
};

struct RunMetrics {
  int runs = 0, successes = 0;
  double success_rate = 0;        // 0..1
  double penalized_planning = 0;  // PPC, 1..C
};

// Fails (InvalidArgument) on no runs, C < 1, or a success at a cycle outside 1..C.
absl::StatusOr<RunMetrics> AggregateRuns(const std::vector<RunOutcome>& runs, int budget);

}  // namespace vicx
