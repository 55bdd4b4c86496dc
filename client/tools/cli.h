// Helpers shared by the `vicx <verb>` command implementations: one error style, one flag style.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "core/base/flags.h"

namespace vicx {

// Prints "vicx: MESSAGE" to stderr; exit code 2 for invalid arguments, 1 otherwise.
int Fail(const absl::Status& st);

// The error for a required flag left empty: "--dataset: a dataset directory is required".
absl::Status Required(const std::string& value, const char* flag, const char* what);

// Parses flags; returns -1 to continue, or the exit code (0 after --help).
int ParseOrExit(FlagSet& flags, int argc, char** argv, bool allow_positional = false);

std::vector<std::string> SplitList(const std::string& s);

// Verbs that talk to a vicx-server (rpc_commands.cc).
int TranslateCommand(int argc, char** argv);
int BenchCommand(int argc, char** argv);
int ExecuteCommand(int argc, char** argv);  // open loop, C = 0
// `vicx eval` and its sub-verbs (eval_command.cc).
int EvalCommand(int argc, char** argv);

}  // namespace vicx
