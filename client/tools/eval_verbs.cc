// `vicx eval`, `vicx eval merge`, `vicx eval report`: flags -> client/eval/eval_run.h.
#include <cstdio>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "client/eval/eval_report.h"
#include "client/eval/eval_run.h"
#include "client/eval/run_log.h"
#include "client/tools/cli.h"
#include "core/base/file_util.h"
#include "sim/gl_context.h"

namespace vicx {
namespace {

// The grid: `fallback` with the axes given on the command line replaced.
absl::Status GridFromFlags(const EvalGrid& fallback, const std::string& tasks,
                           const std::string& embodiments, const std::string& translators,
                           EvalGrid* grid) {
  *grid = fallback;
  if (!tasks.empty()) grid->tasks = SplitList(tasks);
  if (!embodiments.empty()) {
    grid->embodiments.clear();
    for (const std::string& e : SplitList(embodiments)) {
      auto p = sim::ParseEmbodiment(e);
      if (!p.ok()) return UnderFlag(p.status(), "--embodiments");
      grid->embodiments.push_back(*p);
    }
  }
  if (!translators.empty()) {
    grid->translators.clear();
    for (const std::string& t : SplitList(translators)) {
      auto k = ParseTranslator(t);
      if (!k.ok()) return k.status();
      grid->translators.push_back(*k);
    }
  }
  return absl::OkStatus();
}

int Merge(int argc, char** argv) {
  std::string inputs, out;
  FlagSet f(
      "vicx eval merge",
      "Joins the run logs of shards (vicx eval --shard i/n) into one log and writes its tables.");
  f.String("inputs", &inputs, "comma-separated runs.jsonl files (required)");
  f.String("out", &out, "output directory for the merged runs.jsonl and tables (required)");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = Required(inputs, "--inputs", "run log files"); !st.ok()) return Fail(st);
  if (absl::Status st = Required(out, "--out", "an output directory"); !st.ok()) return Fail(st);
  std::vector<RunLogContents> logs;
  const std::vector<std::string> names = SplitList(inputs);
  for (const std::string& n : names) {
    auto c = ReadRunLog(n);
    if (!c.ok()) return Fail(c.status());
    logs.push_back(std::move(*c));
  }
  auto merged = MergeRunLogs(logs, names);
  if (!merged.ok()) return Fail(merged.status());
  if (absl::Status st = MakeDirs(out); !st.ok()) return Fail(st);
  const std::string path = JoinPath(out, "runs.jsonl");
  if (PathExists(path)) {
    return Fail(
        absl::AlreadyExistsError(absl::StrCat(path, " exists; merge into a new directory")));
  }
  if (absl::Status st = WriteRunLog(path, *merged); !st.ok()) return Fail(st);
  auto md = WriteEvalReport(*merged, out);
  if (!md.ok()) return Fail(md.status());
  std::fputs(md->c_str(), stdout);
  spdlog::info("merged {} runs from {} logs into {}", merged->records.size(), logs.size(), path);
  return 0;
}

int Report(int argc, char** argv) {
  std::string runs, out;
  FlagSet f("vicx eval report",
            "Writes the tables and charts of a run log (also of a partial one).");
  f.String("runs", &runs, "runs.jsonl file (required)");
  f.String("out", &out, "output directory (empty: the log's directory)");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = Required(runs, "--runs", "a run log"); !st.ok()) return Fail(st);
  auto c = ReadRunLog(runs);
  if (!c.ok()) return Fail(c.status());
  if (out.empty())
    out = runs.rfind('/') == std::string::npos ? "." : runs.substr(0, runs.rfind('/'));
  auto md = WriteEvalReport(*c, out);
  if (!md.ok()) return Fail(md.status());
  std::fputs(md->c_str(), stdout);
  return 0;
}

}  // namespace

int EvalCommand(int argc, char** argv) {
  if (argc >= 1 && std::string(argv[0]) == "merge") return Merge(argc - 1, argv + 1);
  if (argc >= 1 && std::string(argv[0]) == "report") return Report(argc - 1, argv + 1);
  EvalOptions o;
  std::string tasks, embodiments, translators, shard = "0/1", segment = "learned", gl = "osmesa";
  int64_t seed_start = int64_t(kEvalSeedStart);
  int seeds = -1;
  bool quick = false, quiet = false;
  DegradationFlags deg;
  FlagSet f(
      "vicx eval",
      "Closed-loop VICX (the paper's Algorithm 2) over a grid of tasks x embodiments x seeds\n"
      "x translators; prints the paper-style tables. Re-running the same command resumes.\n"
      "Also: `vicx eval merge` (join shards), `vicx eval report` (tables of a run log).");
  f.String("out", &o.out_dir, "output directory: runs.jsonl, tables, charts, logs (required)");
  f.Bool("quick", &quick, "a small grid (3 tasks, 2 seeds, canonical, true + v2t5): minutes");
  f.String("tasks", &tasks, "comma-separated tasks (empty: the 9 evaluation tasks + sweep-soccer)");
  f.Int("seeds", &seeds, "seeds per task (-1: 20, or 2 with --quick)");
  f.Int("seed-start", &seed_start, "first seed");
  f.String("embodiments", &embodiments,
           "comma-separated: canonical, industrial (empty: both; metaworld with --scene-dir)");
  f.String("translators", &translators, "comma-separated: true, v2t5, v2t0, knn (empty: all)");
  f.Int("budget", &o.budget, "planning cycles C");
  f.Int("horizon", &o.horizon, "plan frames after the first");
  f.String("shard", &shard, "run only shard I of N of the grid (I/N)");
  f.Int("workers", &o.workers, "parallel worker processes");
  f.Int("max-new-runs", &o.max_new_runs, "stop after this many new runs (-1: no limit)");
  f.String("server", &o.server, "address of a running vicx-server (empty: start one)");
  f.String("store", &o.store_dir,
           "reference store, for a vicx-server started here or --in-process");
  f.String("model", &o.model_dir, "V2T-ICON model directory");
  f.String("ann-index", &o.ann_index, "HNSW index for a vicx-server started here");
  f.Bool("in-process", &o.in_process, "translate inside each worker instead of over gRPC");
  f.String("planner", &o.planner,
           "videogen (start vicx-videogen), oracle (in each worker), grpc://HOST:PORT, "
           "http://HOST:PORT/PATH");
  f.Bool("full-scene", &o.full_scene, "oracle plans as full-scene frames (segmented by --segment)");
  f.String("segment", &segment,
           "full-scene frames -> arm-only: learned (the learned segmenter, on the server), mask\n"
           "      (the oracle's render masks: perfect segmentation) or color-key");
  f.String("segmenter", &o.segmenter_dir,
           "learned arm segmenter directory, for a vicx-server started here or --in-process");
  f.String("prompts", &o.prompts_dir, "directory of TASK.txt prompts");
  f.String("scene-dir", &o.scene_dir,
           "load Meta-World's own MJCF files from this directory (the grid's defaults are then "
           "Meta-World's arm, metaworld, on every task but our stress task)");
  f.Int("width", &o.render.width, "render width");
  f.Int("height", &o.render.height, "render height");
  f.String("camera", &o.render.camera, "camera name");
  f.String("gl", &gl, "offscreen GL backend: osmesa or egl");
  f.Bool("videos", &o.videos,
         "also write OUT/videos/<run>.mp4: each plan beside its execution, with the translated "
         "and the executed hand paths drawn (one extra render a step)");
  f.Bool("quiet", &quiet, "no progress bar");
  deg.Register(f);
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  const EvalGrid defaults = quick ? QuickGrid() : DefaultGrid();
  if (absl::Status st = GridFromFlags(o.scene_dir.empty() ? defaults : OnMetaWorldScenes(defaults),
                                      tasks, embodiments, translators, &o.grid);
      !st.ok())
    return Fail(st);
  if (seeds >= 0) o.grid.seeds = seeds;
  if (seed_start < 0) return Fail(absl::InvalidArgumentError("--seed-start: must be >= 0"));
  o.grid.seed_start = uint64_t(seed_start);
  auto sh = ParseShard(shard);
  if (!sh.ok()) return Fail(sh.status());
  o.shard = *sh;
  auto seg = ParseSegmentMethod(segment);
  if (!seg.ok()) return Fail(seg.status());
  o.segment = *seg;
  auto backend = sim::ParseGlBackend(gl);
  if (!backend.ok())
    return Fail(absl::InvalidArgumentError("--gl: " + std::string(backend.status().message())));
  o.render.backend = *backend;
  if (o.render.width < 16 || o.render.height < 16 || o.render.width > 1024 ||
      o.render.height > 1024) {
    return Fail(absl::InvalidArgumentError("--width/--height: must be within 16..1024"));
  }
  auto profile = deg.Resolve();
  if (!profile.ok()) return Fail(profile.status());
  o.profile = *profile;
  o.progress = !quiet;
  auto sum = RunEval(o);
  if (!sum.ok()) return Fail(sum.status());
  std::fputs(sum->report_md.c_str(), stdout);
  spdlog::info("eval: {} runs planned, {} done before, {} run now, in {:.1f} s{}", sum->planned,
               sum->already_done, sum->ran, sum->seconds,
               sum->complete ? "" : " (stopped early: run the same command again to continue)");
  return 0;
}

}  // namespace vicx
