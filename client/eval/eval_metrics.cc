#include "client/eval/eval_metrics.h"

#include "absl/strings/str_cat.h"

namespace vicx {

absl::StatusOr<RunMetrics> AggregateRuns(const std::vector<RunOutcome>& runs, int budget) {
  if (budget < 1) return absl::InvalidArgumentError("budget: must be >= 1");
  if (runs.empty()) return absl::InvalidArgumentError("runs: no runs to aggregate");
  RunMetrics m;
  double penalized = 0;
  for (size_t i = 0; i < runs.size(); ++i) {
    const RunOutcome& r = runs[i];
    if (r.success && (r.cycles < 1 || r.cycles > budget)) {
      return absl::InvalidArgumentError(
          absl::StrCat("runs[", i, "]: succeeded at cycle ", r.cycles, ", outside 1..", budget));
    }
    m.successes += r.success;
    penalized += r.success ? r.cycles : budget;
  }
  m.runs = int(runs.size());
  m.success_rate = double(m.successes) / m.runs;
  m.penalized_planning = penalized / m.runs;
  return m;
}

}  // namespace vicx
