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

// The help of every --embodiment flag (resolved by sim::ResolveEmbodiment).
inline constexpr char kEmbodimentHelp[] =
    "canonical, industrial, metaworld or family:SEED, an arm of the drawn family (empty: "
    "canonical; metaworld with --scene-dir)";
inline constexpr char kSceneDirHelp[] = "load Meta-World's own MJCF files from this directory";

// The verbs, one file each group; argv starts after the verb.
int CollectCommand(int argc, char** argv);  // data_verbs.cc
int DemoCommand(int argc, char** argv);
int DatasetCommand(int argc, char** argv);             // dataset verify
int IndexCommand(int argc, char** argv);               // index_verbs.cc: build, add, info, ann
int EvalTranslationCommand(int argc, char** argv);     // model_verbs.cc
int EvalSegmentationCommand(int argc, char** argv);    // model_verbs.cc
int CalibrateSegmenterCommand(int argc, char** argv);  // model_verbs.cc
int CalibrateGateCommand(int argc, char** argv);
int CalibrateAgreementCommand(int argc, char** argv);
int FitGripperCommand(int argc, char** argv);
int ModelCommand(int argc, char** argv);      // model upgrade
int EvalCommand(int argc, char** argv);       // eval_verbs.cc: eval, eval merge, eval report
int TranslateCommand(int argc, char** argv);  // service_verbs.cc: talk to a vicx-server
int BenchCommand(int argc, char** argv);
int ExecuteCommand(int argc, char** argv);  // open loop, C = 0

}  // namespace vicx
