// What the small networks' trainers (vicx-train-encoder, vicx-train-segmenter) share on their
// command lines: a flag's range check with the flag named, the failure line and exit code, and
// parsing with --help.
#pragma once

#include "absl/status/status.h"
#include "core/base/flags.h"

namespace vicx::train {

// INVALID_ARGUMENT "--FLAG: must be within LO..HI" unless lo <= v <= hi.
absl::Status FlagWithin(const char* flag, double v, double lo, double hi);

// Prints "PROGRAM: message" to stderr; 2 for INVALID_ARGUMENT (a usage error), else 1.
int TrainerFail(const char* program, const absl::Status& st);

// Parses `f`; -1 to go on, else the exit code (0 after printing --help).
int TrainerParse(const char* program, FlagSet& f, int argc, char** argv);

}  // namespace vicx::train
