#include "client/model/train/trainer_cli.h"

#include <cstdio>
#include <string>

#include "absl/strings/str_cat.h"

namespace vicx::train {

absl::Status FlagWithin(const char* flag, double v, double lo, double hi) {
  if (!(v >= lo && v <= hi)) {
    return absl::InvalidArgumentError(absl::StrCat("--", flag, ": must be within ", lo, "..", hi));
  }
  return absl::OkStatus();
}

int TrainerFail(const char* program, const absl::Status& st) {
  const std::string msg(st.message());
  const std::string prefix = absl::StrCat(program, ": ");
  std::fprintf(stderr, "%s%s\n", msg.rfind(program, 0) == 0 ? "" : prefix.c_str(), msg.c_str());
  return st.code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
}

int TrainerParse(const char* program, FlagSet& f, int argc, char** argv) {
  if (absl::Status st = f.Parse(argc, argv); !st.ok()) return TrainerFail(program, st);
  if (f.help_requested()) {
    std::fputs(f.Usage().c_str(), stdout);
    return 0;
  }
  return -1;
}

}  // namespace vicx::train
