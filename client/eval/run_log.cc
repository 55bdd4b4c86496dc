#include "client/eval/run_log.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <set>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/base/file_util.h"
#include "core/base/sha256.h"
#include "core/base/status_macros.h"

namespace vicx {
namespace {

using nlohmann::json;

constexpr int kFormat = 1;

json HeaderJson(const json& settings) {
  return {{"vicx_eval_log", kFormat}, {"settings", settings}};
}

bool SameOutcome(const RunRecord& a, const RunRecord& b) {
  const bool same_states =
      a.states_sha256.empty() || b.states_sha256.empty() || a.states_sha256 == b.states_sha256;
  return a.success == b.success && a.cycles == b.cycles && a.steps == b.steps &&
         a.cycle_steps == b.cycle_steps && same_states;
}

}  // namespace

json RecordToJson(const RunRecord& r) {
  json j = {{"key", r.run.Key()},
            {"task", r.run.task},
            {"embodiment", sim::EmbodimentName(r.run.embodiment)},
            {"translator", TranslatorName(r.run.translator)},
            {"seed", r.run.seed},
            {"success", r.success},
            {"cycles", r.cycles},
            {"steps", r.steps},
            {"seconds", r.seconds},
            {"cycle_steps", r.cycle_steps}};
  if (!r.states_sha256.empty()) j["states_sha256"] = r.states_sha256;
  return j;
}

absl::StatusOr<RunRecord> RecordFromJson(const json& j) {
  RunRecord r;
  try {
    r.run.task = j.at("task").get<std::string>();
    auto e = sim::ParseEmbodiment(j.at("embodiment").get<std::string>());
    if (!e.ok())
      return absl::InvalidArgumentError(absl::StrCat("embodiment: ", e.status().message()));
    r.run.embodiment = *e;
    auto k = ParseTranslator(j.at("translator").get<std::string>());
    if (!k.ok())
      return absl::InvalidArgumentError(absl::StrCat("translator: ", k.status().message()));
    r.run.translator = *k;
    r.run.seed = j.at("seed").get<uint64_t>();
    r.success = j.at("success").get<bool>();
    r.cycles = j.at("cycles").get<int>();
    r.steps = j.at("steps").get<int>();
    r.seconds = j.at("seconds").get<double>();
    r.cycle_steps = j.at("cycle_steps").get<std::vector<int>>();
    if (j.contains("states_sha256")) r.states_sha256 = j.at("states_sha256").get<std::string>();
    if (j.at("key").get<std::string>() != r.run.Key()) {
      return absl::InvalidArgumentError("key: does not match task/embodiment/translator/seed");
    }
  } catch (const json::exception& e) {
    return absl::InvalidArgumentError(e.what());
  }
  if (r.cycles < 0 || r.steps < 0 || int(r.cycle_steps.size()) != r.cycles) {
    return absl::InvalidArgumentError("cycles/steps/cycle_steps: inconsistent");
  }
  if (!r.states_sha256.empty() && !IsLowerHex(r.states_sha256, 64)) {
    return absl::InvalidArgumentError("states_sha256: not 64 lower-case hex digits");
  }
  return r;
}

std::string SettingsDifference(const json& a, const json& b) {
  if (a == b) return "";
  if (a.is_object() && b.is_object()) {
    std::set<std::string> keys;
    for (auto it = a.begin(); it != a.end(); ++it) keys.insert(it.key());
    for (auto it = b.begin(); it != b.end(); ++it) keys.insert(it.key());
    for (const std::string& k : keys) {
      const json va = a.contains(k) ? a[k] : json(), vb = b.contains(k) ? b[k] : json();
      if (va != vb) return absl::StrCat(k, ": ", va.dump(), " vs ", vb.dump());
    }
  }
  return absl::StrCat(a.dump(), " vs ", b.dump());
}

absl::StatusOr<RunLogContents> ReadRunLog(const std::string& path) {
  VICX_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  RunLogContents out;
  if (!text.empty() && text.back() != '\n') {
    out.dropped_torn_line = true;
    text.erase(text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1);
  }
  std::vector<absl::string_view> lines = absl::StrSplit(text, '\n', absl::SkipEmpty());
  if (lines.empty()) return absl::DataLossError(absl::StrCat(path, ": no header line"));
  std::set<std::string> keys;
  for (size_t i = 0; i < lines.size(); ++i) {
    const json j = json::parse(lines[i], nullptr, /*allow_exceptions=*/false);
    const std::string where = absl::StrCat(path, ":", i + 1);
    if (j.is_discarded()) return absl::DataLossError(absl::StrCat(where, ": not JSON"));
    if (i == 0) {
      if (!j.is_object() || j.value("vicx_eval_log", 0) != kFormat || !j.contains("settings")) {
        return absl::DataLossError(absl::StrCat(where, ": not a vicx eval run log header"));
      }
      out.settings = j["settings"];
      continue;
    }
    auto r = RecordFromJson(j);
    if (!r.ok()) return absl::DataLossError(absl::StrCat(where, ": ", r.status().message()));
    if (!keys.insert(r->run.Key()).second) {
      return absl::DataLossError(absl::StrCat(where, ": run ", r->run.Key(), " recorded twice"));
    }
    out.records.push_back(std::move(*r));
  }
  return out;
}

absl::StatusOr<RunLog> RunLog::Open(const std::string& path, const json& settings) {
  if (!PathExists(path)) {
    VICX_RETURN_IF_ERROR(WriteFileAtomic(path, HeaderJson(settings).dump() + "\n"));
  }
  VICX_ASSIGN_OR_RETURN(RunLogContents c, ReadRunLog(path));
  if (const std::string d = SettingsDifference(c.settings, settings); !d.empty()) {
    return absl::FailedPreconditionError(
        absl::StrCat(path, " holds runs made with other settings (", d,
                     "); use another --out, or the same settings"));
  }
  const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) return absl::UnavailableError(absl::StrCat(path, ": ", std::strerror(errno)));
  RunLog log(path, fd);
  if (c.dropped_torn_line) {
    // Cut the unfinished line off so the next append starts on a line of its own.
    VICX_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
    const off_t keep = off_t(text.rfind('\n') + 1);
    if (::ftruncate(fd, keep) != 0 || ::fsync(fd) != 0) {
      return absl::UnavailableError(absl::StrCat(path, ": cannot truncate a torn line"));
    }
    spdlog::warn("{}: dropped an unfinished last line (a run killed while being written)", path);
  }
  if (::lseek(fd, 0, SEEK_END) < 0) return absl::UnavailableError(absl::StrCat(path, ": lseek"));
  for (RunRecord& r : c.records) log.done_.emplace(r.run.Key(), std::move(r));
  return log;
}

RunLog::RunLog(RunLog&& o) noexcept
    : path_(std::move(o.path_)), fd_(o.fd_), done_(std::move(o.done_)) {
  o.fd_ = -1;
}

RunLog::~RunLog() {
  if (fd_ >= 0) ::close(fd_);
}

absl::Status RunLog::Append(const RunRecord& r) {
  const std::string key = r.run.Key();
  if (done_.count(key))
    return absl::AlreadyExistsError(absl::StrCat("run ", key, " is recorded already"));
  VICX_RETURN_IF_ERROR(WriteAll(fd_, RecordToJson(r).dump() + "\n", path_));
  if (::fsync(fd_) != 0) return absl::UnavailableError(absl::StrCat(path_, ": fsync failed"));
  done_.emplace(key, r);
  return absl::OkStatus();
}

absl::Status WriteRunLog(const std::string& path, const RunLogContents& c) {
  std::string text = HeaderJson(c.settings).dump() + "\n";
  for (const RunRecord& r : c.records) text += RecordToJson(r).dump() + "\n";
  return WriteFileAtomic(path, text);
}

absl::StatusOr<RunLogContents> MergeRunLogs(const std::vector<RunLogContents>& logs,
                                            const std::vector<std::string>& names) {
  if (logs.empty()) return absl::InvalidArgumentError("--inputs: nothing to merge");
  RunLogContents out;
  out.settings = logs[0].settings;
  std::map<std::string, std::pair<RunRecord, std::string>> seen;
  for (size_t i = 0; i < logs.size(); ++i) {
    if (const std::string d = SettingsDifference(logs[i].settings, out.settings); !d.empty()) {
      return absl::FailedPreconditionError(
          absl::StrCat(names[i], " was run with other settings than ", names[0], " (", d, ")"));
    }
    for (const RunRecord& r : logs[i].records) {
      auto [it, fresh] = seen.emplace(r.run.Key(), std::make_pair(r, names[i]));
      if (fresh) {
        out.records.push_back(r);
      } else if (!SameOutcome(it->second.first, r)) {
        return absl::FailedPreconditionError(absl::StrCat("run ", r.run.Key(),
                                                          " has different outcomes in ",
                                                          it->second.second, " and ", names[i]));
      }
    }
  }
  return out;
}

}  // namespace vicx
