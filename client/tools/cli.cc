#include "client/tools/cli.h"

#include <cstdio>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace vicx {

int Fail(const absl::Status& st) {
  std::fprintf(stderr, "vicx: %s\n", std::string(st.message()).c_str());
  return st.code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
}

absl::Status Required(const std::string& value, const char* flag, const char* what) {
  if (!value.empty()) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(flag, ": ", what, " is required"));
}

int ParseOrExit(FlagSet& flags, int argc, char** argv, bool allow_positional) {
  if (absl::Status st = flags.Parse(argc, argv, allow_positional); !st.ok()) return Fail(st);
  if (flags.help_requested()) {
    std::fputs(flags.Usage().c_str(), stdout);
    return 0;
  }
  return -1;
}

std::vector<std::string> SplitList(const std::string& s) {
  return absl::StrSplit(s, ',', absl::SkipWhitespace());
}

}  // namespace vicx
