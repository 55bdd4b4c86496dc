// The per-run record file of `vicx eval`: JSON Lines, one finished closed-loop run per line,
// appended and fsynced as each run ends, so a killed evaluation resumes where it stopped.
//
// Line 1 is a header with the settings every run in the file shares (budget, horizon, the
// planner's degradation profile, the model and store identities, ...); resuming or merging
// files with other settings is refused, naming the setting, so no table mixes two protocols.
// A line cut short by a kill (no final newline) is dropped on open, since its run did not
// finish; any other malformed line, or a run recorded twice, is an error: nothing is counted
// twice and nothing is silently lost.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "client/eval/eval_grid.h"

namespace vicx {

struct RunRecord {
  EvalRun run;
  bool success = false;
  int cycles = 0;  // planning cycles used
  int steps = 0;   // env steps executed
  double seconds = 0;
  std::vector<int> cycle_steps;  // env steps per cycle
  // sha256 of every state the translator gave (their float32 bytes), all cycles in order, so that
  // two evaluations can be checked to have translated alike; optional (empty when absent).
  std::string states_sha256;
};

nlohmann::json RecordToJson(const RunRecord& r);
absl::StatusOr<RunRecord> RecordFromJson(const nlohmann::json& j);

struct RunLogContents {
  nlohmann::json settings;
  std::vector<RunRecord> records;  // in file order
  bool dropped_torn_line = false;
};

// Reads and checks a whole file (see the header comment for what is an error).
absl::StatusOr<RunLogContents> ReadRunLog(const std::string& path);

class RunLog {
 public:
  // Creates `path` with `settings`, or opens an existing file whose settings equal them
  // (dropping a torn last line from the file).
  static absl::StatusOr<RunLog> Open(const std::string& path, const nlohmann::json& settings);
  RunLog(RunLog&& o) noexcept;
  RunLog& operator=(RunLog&&) = delete;
  ~RunLog();

  const std::map<std::string, RunRecord>& done() const { return done_; }
  // Appends one line and fsyncs it; a key already present is an error.
  absl::Status Append(const RunRecord& r);

 private:
  RunLog(std::string path, int fd) : path_(std::move(path)), fd_(fd) {}
  std::string path_;
  int fd_ = -1;
  std::map<std::string, RunRecord> done_;
};

// Writes a new log file (atomically) holding `contents`; used by merge.
absl::Status WriteRunLog(const std::string& path, const RunLogContents& contents);

// Merges logs with equal settings; a run present in several must have the same outcome in each.
absl::StatusOr<RunLogContents> MergeRunLogs(const std::vector<RunLogContents>& logs,
                                            const std::vector<std::string>& names);

// "" when equal, otherwise the first differing setting ("budget: 10 vs 5").
std::string SettingsDifference(const nlohmann::json& a, const nlohmann::json& b);

}  // namespace vicx
