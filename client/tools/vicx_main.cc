// `vicx <verb> --flag value ...`: the VICX command-line tool.
//
// Verbs: collect, demo, dataset verify (data_verbs.cc); index build|add|info|ann
// (index_verbs.cc); eval-translation, eval-segmentation, calibrate-segmenter, calibrate-gate,
// calibrate-agreement, fit-gripper, model upgrade (model_verbs.cc); eval, eval merge, eval report
// (eval_verbs.cc); execute, translate, bench (service_verbs.cc). Each verb owns its flags; `vicx
// VERB --help` lists them.
#include <cstdio>
#include <string>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "client/tools/cli.h"

namespace vicx {
namespace {

constexpr char kUsage[] = R"(usage: vicx <verb> [--flag value ...]

verbs:
  collect          roll out the scripted experts and write the expert dataset
  demo             one expert episode per task, as MP4 videos of RGB beside arm-only frames
  dataset verify   check a dataset's manifest and every file's size (and sha256 with --checksums)
  index build      encode a dataset's arm-only frames into a new sharded reference store
  index add        append a dataset's new episodes to a store as one more shard
  index info       a store's encoder, size and shards (verifies every shard's sha256)
  index ann        build an approximate-search (HNSW) index over a store for vicx-server
  eval-translation translation accuracy of a model on held-out expert videos (V2T-ICON, N=0, kNN)
  eval-segmentation  mask IoU of the learned segmenter, colour key and background difference
  calibrate-segmenter  set the learned segmenter's threshold from validation videos
  calibrate-gate   set a model's context gate from validation videos of its training embodiment
  calibrate-agreement  set a model's window agreement check from validation videos of its arms
  fit-gripper      fit a model's gripper head (opening read from a crop at the hand) on episodes
  model upgrade    move a model's context gate and gripper head out of model.json (older models)
  eval             closed-loop VICX over tasks x seeds x embodiments x translators: the paper's tables
  eval merge       join the run logs of --shard runs into one log and its tables
  eval report      the tables and charts of a run log
  execute          open loop (C = 0): translate one external plan video and execute it
  translate        send a video (full-scene or arm-only) to a vicx-server, print its trajectory
  bench            load benchmark of running vicx-servers (concurrency sweep, side by side)

`vicx <verb> --help` lists the verb's flags.
)";

}  // namespace
}  // namespace vicx

int main(int argc, char** argv) {
  // Log lines go to stderr so that what a verb prints on stdout (reports, tables) stays clean.
  spdlog::set_default_logger(spdlog::stderr_color_mt("vicx"));
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "help") {
    std::fputs(vicx::kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string verb = argv[1];
  if (verb == "collect") return vicx::CollectCommand(argc - 2, argv + 2);
  if (verb == "demo") return vicx::DemoCommand(argc - 2, argv + 2);
  if (verb == "dataset") return vicx::DatasetCommand(argc - 2, argv + 2);
  if (verb == "index") return vicx::IndexCommand(argc - 2, argv + 2);
  if (verb == "eval-translation") return vicx::EvalTranslationCommand(argc - 2, argv + 2);
  if (verb == "eval-segmentation") return vicx::EvalSegmentationCommand(argc - 2, argv + 2);
  if (verb == "calibrate-segmenter") return vicx::CalibrateSegmenterCommand(argc - 2, argv + 2);
  if (verb == "calibrate-gate") return vicx::CalibrateGateCommand(argc - 2, argv + 2);
  if (verb == "calibrate-agreement") return vicx::CalibrateAgreementCommand(argc - 2, argv + 2);
  if (verb == "fit-gripper") return vicx::FitGripperCommand(argc - 2, argv + 2);
  if (verb == "model") return vicx::ModelCommand(argc - 2, argv + 2);
  if (verb == "eval") return vicx::EvalCommand(argc - 2, argv + 2);
  if (verb == "execute") return vicx::ExecuteCommand(argc - 2, argv + 2);
  if (verb == "translate") return vicx::TranslateCommand(argc - 2, argv + 2);
  if (verb == "bench") return vicx::BenchCommand(argc - 2, argv + 2);
  std::fprintf(stderr, "vicx: unknown verb '%s'\n\n%s", verb.c_str(), vicx::kUsage);
  return 2;
}
