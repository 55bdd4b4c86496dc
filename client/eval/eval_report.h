// The tables and charts of `vicx eval`, from a run log: per-task success rate (SR) and penalized
// planning count (PPC, Appendix B.2), aggregated over the union of runs like the paper.
//
// Written into a directory, each table as Markdown and CSV:
//   table1-sr.{md,csv}            SR per task and translator, per embodiment (the paper's
//                                 Table 1 layout, our translators as its columns)
//   table2-context-canonical.*    5 contexts vs no context, SR and PPC (the paper's Table 2)
//   table3-context-industrial.*   the same under the cross-embodiment shift (Table 3)
//   summary.csv                   every (task, embodiment, translator) cell, long form
//   chart-overall.png             overall SR and PPC per translator, canonical vs industrial
//   chart-context.png             SR per task, 5 vs 0 contexts, canonical vs industrial
//   report.md                     the settings and all tables
// "Overall" is over the tasks other than the sweep-soccer stress task, which gets its own row.
#pragma once

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/eval/run_log.h"

namespace vicx {

// Returns report.md's text (also written to `out_dir`).
absl::StatusOr<std::string> WriteEvalReport(const RunLogContents& log, const std::string& out_dir);

}  // namespace vicx
