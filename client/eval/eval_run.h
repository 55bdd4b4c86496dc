// `vicx eval`: the paper's closed-loop evaluation over a grid (client/eval/eval_grid.h), the three
// parties of Algorithm 2 as separate processes by default.
//
// Translation: a running vicx-server (--server), one started here from --store/--model (the
// default when a store is given), or the model loaded in each worker (--in-process). Planning:
// a vicx-videogen started here (the default), the oracle in each worker, or any grpc:// or
// http:// endpoint. Runs are spread over --workers forked processes; each finished run is
// appended to OUT/runs.jsonl and fsynced (client/eval/run_log.h), so re-running the same command
// after a kill skips finished runs; --shard i/n splits a grid across machines and `vicx eval
// merge` joins the logs. The tables and charts (client/eval/eval_report.h) are written to OUT;
// --videos adds one MP4 per run (client/eval/run_video.h).
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "client/eval/eval_grid.h"
#include "client/loop/plan_degradation.h"
#include "client/loop/plan_translators.h"
#include "sim/renderer.h"

namespace vicx {

struct EvalOptions {
  std::string out_dir;
  EvalGrid grid = DefaultGrid();
  Shard shard;
  int budget = 10;
  int horizon = 50;
  int workers = 2;
  int max_new_runs = -1;  // stop after this many new runs (-1: no limit)
  bool progress = true;
  // Translation.
  std::string server;  // host:port of a running vicx-server
  std::string store_dir, model_dir = "models/v2t-icon-cpu", ann_index;
  bool in_process = false;
  // Planning.
  std::string planner = "videogen";  // videogen | oracle | grpc://HOST:PORT | http://HOST:PORT/PATH
  DegradationProfile profile;        // for videogen and oracle
  bool full_scene = false;           // oracle frames as full scene + masks
  // How full-scene plans are cut out: the learned segmenter (on the server, or loaded in each
  // worker with --in-process), the oracle's render masks, or a colour key.
  SegmentMethod segment = SegmentMethod::kLearned;
  std::string segmenter_dir = "models/arm-segmenter";
  std::string prompts_dir = "models/prompts";
  // Meta-World's own scene files (--scene-dir), for the simulator and the planner; empty: ours.
  std::string scene_dir;
  sim::RenderOptions render;
  bool videos = false;  // OUT/videos/<run>.mp4 per run (client/eval/run_video.h)
};

struct EvalSummary {
  int planned = 0, already_done = 0, ran = 0;
  bool complete = false;
  double seconds = 0;
  std::string report_md;
};

absl::StatusOr<EvalSummary> RunEval(const EvalOptions& options);

// The prompt of `task` for `embodiment`: DIR/TASK.txt with {robot} and {scene} filled in.
absl::StatusOr<std::string> LoadPrompt(const std::string& dir, const std::string& task,
                                       sim::Embodiment embodiment);

}  // namespace vicx
