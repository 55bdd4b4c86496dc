// `vicx <verb> --flag value ...`: the VICX command-line tool.
//
// Verbs: collect, demo, dataset verify, index build|add|info, eval-translation, translate, bench.
// Each verb owns its flags; `vicx VERB --help` lists them.
#include <chrono>
#include <cstdio>
#include <string>
#include <tuple>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "client/model/calibrate_gate.h"
#include "client/tools/cli.h"
#include "client/data/collect.h"
#include "client/data/demo.h"
#include "client/model/eval_translation.h"
#include "client/model/fit_gripper.h"
#include "core/ann/ann_index.h"
#include "core/encoders/arm_mask.h"
#include "core/data/dataset.h"
#include "core/base/file_util.h"
#include "core/base/flags.h"
#include "core/data/store.h"
#include "core/data/store_builder.h"
#include "sim/task_registry.h"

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
  calibrate-gate   set a model's context gate from validation videos of its training embodiment
  fit-gripper      fit a model's gripper head (opening read from a crop at the hand) on episodes
  eval             closed-loop VICX over tasks x seeds x embodiments x translators: the paper's tables
  eval merge       join the run logs of --shard runs into one log and its tables
  eval report      the tables and charts of a run log
  execute          open loop (C = 0): translate one external plan video and execute it
  translate        send a video (MP4 or frame directory) to a vicx-server, print its trajectory
  bench            load benchmark of running vicx-servers (concurrency sweep, side by side)

`vicx <verb> --help` lists the verb's flags.
)";

absl::Status CheckSize(int64_t width, int64_t height) {
  if (width < 16 || height < 16 || width > kMaxFrameSide || height > kMaxFrameSide) {
    return absl::InvalidArgumentError(
        absl::StrCat("--width/--height: must be within 16..", kMaxFrameSide));
  }
  return absl::OkStatus();
}

int Collect(int argc, char** argv) {
  CollectOptions o;
  std::vector<std::string> default_tasks;
  for (const auto& [task, n] : o.tasks) default_tasks.push_back(absl::StrCat(task, ":", n));
  std::string tasks = absl::StrJoin(default_tasks, ",");
  int64_t episodes = 20, seed = 0, width = o.width, height = o.height, workers = 1, max_new = -1;
  bool quiet = false;
  FlagSet f("vicx collect",
            "Rolls out the scripted experts and writes a dataset (see docs/dataset-format.md).\n"
            "Re-running the same command resumes an interrupted collection.");
  f.String("out", &o.out_dir, "output dataset directory (required)");
  f.String("tasks", &tasks,
           "comma-separated TASK or TASK:EPISODES (default: the paper's training split and the "
           "workspace-sweep calibration)");
  f.Int("episodes", &episodes, "episodes for tasks given without :EPISODES");
  f.String("embodiment", &o.embodiment, "canonical or industrial");
  f.Int("seed-start", &seed, "seed of each task's first episode; episode i uses seed-start + i");
  f.Int("width", &width, "frame width in pixels");
  f.Int("height", &height, "frame height in pixels");
  f.String("camera", &o.camera, "camera name");
  f.Bool("rgb", &o.rgb, "also store the full RGB frames");
  f.Int("workers", &workers, "parallel worker processes");
  f.String("gl", &o.gl, "offscreen GL backend: osmesa or egl");
  f.String("scene-dir", &o.scene_dir, "load Meta-World's own MJCF files from this directory");
  f.Int("max-new-episodes", &max_new, "stop after this many new episodes (-1: no limit)");
  f.Bool("quiet", &quiet, "no progress bar");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  auto parsed = ParseTaskCounts(tasks, episodes);
  if (!parsed.ok()) return Fail(parsed.status());
  // Range-check before narrowing to int, so 2^32 + 224 is refused rather than read as 224.
  if (seed < 0) return Fail(absl::InvalidArgumentError("--seed-start: must be >= 0"));
  if (absl::Status st = CheckSize(width, height); !st.ok()) return Fail(st);
  if (workers < 1 || workers > 64)
    return Fail(absl::InvalidArgumentError("--workers: must be within 1..64"));
  o.tasks = *parsed;
  o.seed_start = uint64_t(seed);
  o.width = int(width);
  o.height = int(height);
  o.workers = int(workers);
  o.max_new_episodes = max_new;
  o.progress = !quiet;
  auto sum = RunCollect(o);
  if (!sum.ok()) return Fail(sum.status());
  spdlog::info(
      "collect: {} planned, {} already present, {} collected now ({} frames, {:.1f} frames/s)",
      sum->planned, sum->already_done, sum->collected, sum->frames_collected,
      sum->seconds > 0 ? sum->frames_collected / sum->seconds : 0.0);
  if (sum->complete) {
    spdlog::info(
        "collect: dataset complete: {} frames, {} episodes without expert success; manifest {}",
        sum->total_frames, sum->failures, JoinPath(o.out_dir, "manifest.json"));
  } else {
    spdlog::info("collect: stopped early; run the same command again to continue");
  }
  return 0;
}

int Demo(int argc, char** argv) {
  DemoOptions o;
  std::string tasks = "all", embodiments = "canonical";
  int64_t seed = 0, width = o.width, height = o.height;
  FlagSet f("vicx demo",
            "Runs one scripted-expert episode per task and writes MP4 videos of the\n"
            "RGB frames beside the arm-only frames, plus PNG contact strips.");
  f.String("out", &o.out_dir, "output directory");
  f.String("tasks", &tasks, "comma-separated task names, or 'all'");
  f.String("embodiment", &embodiments, "canonical, industrial, or both (comma-separated)");
  f.Int("seed", &seed, "episode seed");
  f.Int("width", &width, "frame width in pixels");
  f.Int("height", &height, "frame height in pixels");
  f.String("camera", &o.camera, "camera name");
  f.String("gl", &o.gl, "offscreen GL backend: osmesa or egl");
  f.String("scene-dir", &o.scene_dir, "load Meta-World's own MJCF files from this directory");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (tasks != "all") {
    o.tasks = SplitList(tasks);
    if (o.tasks.empty()) return Fail(absl::InvalidArgumentError("--tasks: no task given"));
  }
  o.embodiments = SplitList(embodiments);
  if (seed < 0) return Fail(absl::InvalidArgumentError("--seed: must be >= 0"));
  if (absl::Status st = CheckSize(width, height); !st.ok()) return Fail(st);
  o.seed = uint64_t(seed);
  o.width = int(width);
  o.height = int(height);
  auto rows = RunDemo(o);
  if (!rows.ok()) return Fail(rows.status());
  std::printf("%-24s %-11s %-8s %6s  %s\n", "task", "embodiment", "expert", "steps", "video");
  for (const DemoRow& r : *rows) {
    std::printf("%-24s %-11s %-8s %6d  %s\n", r.task.c_str(), r.embodiment.c_str(),
                r.success ? "success" : "FAILED", r.steps, r.video.c_str());
  }
  return 0;
}

int DatasetVerify(int argc, char** argv) {
  std::string dir;
  bool checksums = false;
  FlagSet f("vicx dataset verify",
            "Checks a dataset: manifest, episode metadata, file sizes,\n"
            "and with --checksums the sha256 of every file.");
  f.String("dataset", &dir, "dataset directory (required)");
  f.Bool("checksums", &checksums, "verify every file's sha256 (reads all data)");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = Required(dir, "--dataset", "a dataset directory"); !st.ok())
    return Fail(st);
  auto man = VerifyDataset(dir, checksums ? Verify::kChecksums : Verify::kSizes);
  if (!man.ok()) return Fail(man.status());
  std::printf("dataset %s: OK, %zu episodes, %lld frames, %dx%d from %s\n", dir.c_str(),
              man->episodes.size(), (long long)man->total_frames, man->width, man->height,
              man->camera.c_str());
  for (const auto& [task, frames] : man->frames_per_task) {
    std::printf("  %-24s %8lld frames\n", task.c_str(), (long long)frames);
  }
  return 0;
}

void IndexFlags(FlagSet& f, StoreBuildOptions& o, std::string& tasks, int64_t& threads,
                bool& quiet) {
  f.String("tasks", &tasks, "comma-separated tasks to index (default: all)");
  f.Bool("include-failures", &o.include_failures, "also index episodes whose expert failed");
  f.Int("threads", &threads, "encoding threads");
  f.Bool("quiet", &quiet, "no progress bar");
}

absl::Status ApplyIndexFlags(StoreBuildOptions& o, const std::string& tasks, int64_t threads,
                             bool quiet) {
  if (threads < 1 || threads > 64)
    return absl::InvalidArgumentError("--threads: must be within 1..64");
  o.threads = int(threads);
  o.tasks = SplitList(tasks);
  o.progress = !quiet;
  return absl::OkStatus();
}

int IndexBuild(int argc, char** argv) {
  StoreBuildOptions o;
  std::string dataset, out, tasks, dtype = "f32";
  int64_t shards = 1, threads = 2;
  bool quiet = false;
  FlagSet f("vicx index build",
            "Encodes every arm-only frame of a dataset with the frozen encoder\n"
            "and writes a new sharded reference store.");
  f.String("dataset", &dataset, "dataset directory (required)");
  f.String("out", &out, "store directory to create (required; must not exist)");
  f.Int("shards", &shards, "number of shards (whole episodes per shard, balanced by frames)");
  f.String("encoder", &o.encoder, "frozen image encoder: silhouette or hog");
  f.String("dtype", &dtype, "stored feature type: f32 or f16");
  f.Int("arm-morph", &o.arm_morph,
        "grow (> 0) or shrink (< 0) the arm by this many pixels before encoding\n"
        "(training augmentation stores only)");
  int64_t mask_size = o.arm_mask_size;
  f.Int("arm-mask-size", &mask_size,
        "keep each entry's arm mask on an N x N grid, for the context gate's\n"
        "re-ranking (224: a pixel a cell of the 224 px frames; 0: no masks)");
  IndexFlags(f, o, tasks, threads, quiet);
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = Required(dataset, "--dataset", "a dataset directory"); !st.ok())
    return Fail(st);
  if (absl::Status st = Required(out, "--out", "a store directory"); !st.ok()) return Fail(st);
  if (shards < 1 || shards > 1024)
    return Fail(absl::InvalidArgumentError("--shards: must be within 1..1024"));
  auto dt = ParseDtype(dtype);
  if (!dt.ok())
    return Fail(absl::InvalidArgumentError(absl::StrCat("--dtype: ", dt.status().message())));
  o.dtype = *dt;
  o.shards = int(shards);
  if (o.arm_morph < -16 || o.arm_morph > 16)
    return Fail(absl::InvalidArgumentError("--arm-morph: must be within -16..16"));
  if (mask_size < 0 || mask_size > kMaxArmMaskSize) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--arm-mask-size: must be within 0..", kMaxArmMaskSize, " (0: no masks)")));
  }
  o.arm_mask_size = int(mask_size);
  if (absl::Status st = ApplyIndexFlags(o, tasks, threads, quiet); !st.ok()) return Fail(st);
  if (absl::Status st = BuildStore(dataset, out, o); !st.ok()) return Fail(st);
  auto store = ReferenceStore::Open(out);
  if (!store.ok()) return Fail(store.status());
  std::printf("store %s: %lld entries in %d shards, %d-D %s features, encoder %s\n", out.c_str(),
              (long long)(*store)->size(), (*store)->num_shards(), (*store)->dim(),
              DtypeName((*store)->dtype()), (*store)->encoder_id().c_str());
  return 0;
}

int IndexAdd(int argc, char** argv) {
  StoreBuildOptions o;
  std::string dataset, store_dir, tasks;
  int64_t threads = 2;
  bool quiet = false;
  FlagSet f("vicx index add",
            "Appends the episodes of a dataset that the store does not hold yet\n"
            "as one new shard (the store's own encoder is used).");
  f.String("store", &store_dir, "store directory (required)");
  f.String("dataset", &dataset, "dataset directory (required)");
  IndexFlags(f, o, tasks, threads, quiet);
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = Required(dataset, "--dataset", "a dataset directory"); !st.ok())
    return Fail(st);
  if (absl::Status st = Required(store_dir, "--store", "a store directory"); !st.ok())
    return Fail(st);
  if (absl::Status st = ApplyIndexFlags(o, tasks, threads, quiet); !st.ok()) return Fail(st);
  auto added = AddToStore(store_dir, dataset, o);
  if (!added.ok()) return Fail(added.status());
  std::printf("added %d episodes to %s\n", *added, store_dir.c_str());
  return 0;
}

int IndexInfo(int argc, char** argv) {
  std::string store_dir;
  FlagSet f("vicx index info", "Opens a store (checking every shard's sha256) and describes it.");
  f.String("store", &store_dir, "store directory (required)");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = Required(store_dir, "--store", "a store directory"); !st.ok())
    return Fail(st);
  auto store = ReferenceStore::Open(store_dir);
  if (!store.ok()) return Fail(store.status());
  const ReferenceStore& s = **store;
  std::printf(
      "store %s: OK\n  encoder %s\n  %lld entries, %zu episodes, %d-D %s features, %d patch "
      "values, arm morph %d px, arm masks %s\n",
      store_dir.c_str(), s.encoder_id().c_str(), (long long)s.size(), s.episodes().size(), s.dim(),
      DtypeName(s.dtype()), s.patch_dim(), s.arm_morph(),
      s.mask_width() > 0 ? absl::StrCat(s.mask_width(), " x ", s.mask_height()).c_str() : "none");
  for (int i = 0; i < s.num_shards(); ++i)
    std::printf("  shard %d: %lld entries\n", i, (long long)s.shard_size(i));
  std::printf("  state bounds (p1..p99):");
  for (int k = 0; k < kStateDim; ++k)
    std::printf(" [%.3f, %.3f]", s.bounds().lo[k], s.bounds().hi[k]);
  std::printf("\n");
  return 0;
}

int IndexAnn(int argc, char** argv) {
  std::string store_dir, out;
  AnnOptions o;
  int threads = 2;
  FlagSet f("vicx index ann",
            "Builds an approximate-search index (FAISS HNSW) over a store's features, for\n"
            "vicx-server --ann-index. The file records the store it was built from.");
  f.String("store", &store_dir, "store directory (required)");
  f.String("out", &out, "index file to write (default: STORE/ann-KIND.faiss)");
  f.String("kind", &o.kind, std::string("index kind: ") + AnnKinds());
  f.Int("m", &o.hnsw_m, "HNSW graph degree");
  f.Int("ef-construction", &o.ef_construction, "HNSW build beam width");
  f.Int("threads", &threads, "build threads");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = Required(store_dir, "--store", "a store directory"); !st.ok())
    return Fail(st);
  if (threads < 1 || threads > 64)
    return Fail(absl::InvalidArgumentError("--threads: must be within 1..64"));
  if (o.hnsw_m < 4 || o.hnsw_m > 128)
    return Fail(absl::InvalidArgumentError("--m: must be within 4..128"));
  if (o.ef_construction < 8 || o.ef_construction > 4096)
    return Fail(absl::InvalidArgumentError("--ef-construction: must be within 8..4096"));
  o.build_threads = threads;
  if (out.empty()) out = JoinPath(store_dir, absl::StrCat("ann-", o.kind, ".faiss"));
  auto store = ReferenceStore::Open(store_dir);
  if (!store.ok()) return Fail(store.status());
  const auto t0 = std::chrono::steady_clock::now();
  auto index = AnnIndex::Build(**store, o);
  if (!index.ok()) return Fail(index.status());
  if (absl::Status st = (*index)->Save(out); !st.ok()) return Fail(st);
  std::printf("index %s: %s over %lld entries, built in %.1f s\n", out.c_str(),
              (*index)->kind().c_str(), (long long)(*index)->size(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}

int EvalTranslation(int argc, char** argv) {
  EvalTranslationOptions o;
  std::string datasets, tasks, report;
  bool quiet = false;
  FlagSet f("vicx eval-translation",
            "Translates held-out expert videos with V2T-ICON (N references and N = 0) and the\n"
            "kNN baseline, and reports xyz and gripper errors per task and embodiment.");
  f.String("model", &o.model_dir, "model directory with model.json + model.safetensors (required)");
  f.String("store", &o.store_dir, "reference store (required)");
  f.String("datasets", &datasets, "comma-separated held-out dataset directories (required)");
  f.String("tasks", &tasks, "only these tasks (comma-separated; default all)");
  f.Int("refs", &o.num_refs, "references per frame (N)");
  f.Int("overlap", &o.overlap, "frames shared by consecutive model windows");
  f.Int("threads", &o.threads, "episodes evaluated in parallel");
  f.Int("query-morph", &o.query_morph,
        "grow (> 0) or shrink (< 0) the arm in the query frames by this many pixels before "
        "encoding (a diagnostic of the embodiment gap)");
  f.String("report", &report, "also write the figures as JSON to this file");
  f.Bool("quiet", &quiet, "no progress bar");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = Required(o.model_dir, "--model", "a model directory"); !st.ok())
    return Fail(st);
  if (absl::Status st = Required(o.store_dir, "--store", "a store directory"); !st.ok())
    return Fail(st);
  if (absl::Status st = Required(datasets, "--datasets", "a dataset directory"); !st.ok())
    return Fail(st);
  if (o.num_refs < 0 || o.num_refs > 32)
    return Fail(absl::InvalidArgumentError("--refs: must be within 0..32"));
  if (o.overlap < 0 || o.overlap > 1000)
    return Fail(absl::InvalidArgumentError("--overlap: must be within 0..1000"));
  if (o.threads < 1 || o.threads > 64)
    return Fail(absl::InvalidArgumentError("--threads: must be within 1..64"));
  if (o.query_morph < -16 || o.query_morph > 16)
    return Fail(absl::InvalidArgumentError("--query-morph: must be within -16..16"));
  o.datasets = SplitList(datasets);
  o.tasks = SplitList(tasks);
  o.report_json = report;
  o.progress = !quiet;
  auto md = RunEvalTranslation(o);
  if (!md.ok()) return Fail(md.status());
  std::fputs(md->c_str(), stdout);
  return 0;
}

int CalibrateGateCommand(int argc, char** argv) {
  CalibrateGateOptions o;
  std::string datasets;
  bool dry_run = false, quiet = false;
  FlagSet f("vicx calibrate-gate",
            "Measures how similar validation frames of the model's training embodiment are to\n"
            "their references, and writes the model's context gate (model.json) from two\n"
            "percentiles of it: see docs/v2t-icon-model.md.");
  f.String("model", &o.model_dir, "model directory whose model.json gets the gate (required)");
  f.String("store", &o.store_dir, "reference store the model is served with (required)");
  f.String("datasets", &datasets,
           "comma-separated validation datasets: held-out episodes of the training tasks and "
           "embodiment (required)");
  f.Int("refs", &o.num_refs, "references per frame (N)");
  f.Double("full-percentile", &o.full_percentile,
           "similarity percentile at and above which the network's output is kept whole");
  f.Double("zero-percentile", &o.zero_percentile,
           "similarity percentile at and below which the references' mean state is used");
  f.Int("rerank-candidates", &o.rerank_candidates,
        "frames at or below the zero-output similarity get the references, among this many "
        "nearest, whose silhouettes overlap theirs best (0: their nearest)");
  f.Double("rerank-spill-weight", &o.rerank_spill_weight,
           "the re-ranking subtracts this many times the share of the frame's silhouette lying "
           "beyond a candidate's from the overlap (0: the overlap alone)");
  f.Int("rerank-mask-grow", &o.rerank_mask_grow,
        "re-rank on the store's arm masks, a candidate grown by this many mask cells for the "
        "spill (0: on the patch grids)");
  f.Int("threads", &o.threads, "search threads");
  f.Bool("dry-run", &dry_run, "print the thresholds, leave model.json as it is");
  f.Bool("quiet", &quiet, "no progress bar");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  for (const auto& [value, flag, what] : {std::tuple{&o.model_dir, "--model", "a model directory"},
                                          {&o.store_dir, "--store", "a store directory"},
                                          {&datasets, "--datasets", "a dataset directory"}}) {
    if (absl::Status st = Required(*value, flag, what); !st.ok()) return Fail(st);
  }
  o.datasets = SplitList(datasets);
  o.write = !dry_run;
  o.progress = !quiet;
  auto c = CalibrateGate(o);
  if (!c.ok()) return Fail(c.status());
  std::printf(
      "context gate: zero_similarity %.5f (p%g), full_similarity %.5f (p%g), re-ranking %d "
      "candidates (spill weight %g, mask grow %d); median %.5f over %lld frames%s\n",
      c->gate.zero_similarity, o.zero_percentile, c->gate.full_similarity, o.full_percentile,
      c->gate.rerank_candidates, c->gate.rerank_spill_weight, c->gate.rerank_mask_grow,
      c->median_similarity, (long long)c->frames,
      dry_run ? " (dry run: model.json unchanged)" : "; model.json written");
  return 0;
}

void PrintGripperScore(const char* what, const GripperScore& s) {
  std::printf(
      "%s %s: %lld frames (%lld without a hand found), mean abs %.4f, open/closed "
      "agreement %.2f%%\n",
      what, s.datasets.c_str(), (long long)s.frames, (long long)s.skipped, s.mean_abs,
      100.0 * s.decision_agreement);
}

int FitGripperCommand(int argc, char** argv) {
  FitGripperOptions o;
  std::string datasets, val;
  int64_t seed = 0;
  double jitter_mm = o.jitter_m * 1000;
  bool dry_run = false, quiet = false;
  FlagSet f("vicx fit-gripper",
            "Fits the model's gripper head, which reads the gripper opening from the arm mask\n"
            "around the translated hand, on recorded episodes of the model's camera, and writes\n"
            "it into model.json: see docs/v2t-icon-model.md.");
  f.String("model", &o.model_dir, "model directory whose model.json gets the head (required)");
  f.String("datasets", &datasets,
           "comma-separated datasets to fit on, e.g. the training dataset and gripper-sweep "
           "episodes (required)");
  f.String("val", &val, "comma-separated datasets to report the head's accuracy on");
  f.Int("stride", &o.stride, "use every stride-th frame of each episode");
  f.Double("jitter-mm", &jitter_mm,
           "crop centres are the true hand moved by up to this much per axis (mm)");
  f.Double("ridge", &o.ridge, "L2 penalty of the ridge regression");
  f.Int("seed", &seed, "seed of the jitter");
  f.Bool("dry-run", &dry_run, "print the fit, leave model.json as it is");
  f.Bool("quiet", &quiet, "no progress bar");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  for (const auto& [value, flag, what] : {std::tuple{&o.model_dir, "--model", "a model directory"},
                                          {&datasets, "--datasets", "a dataset directory"}}) {
    if (absl::Status st = Required(*value, flag, what); !st.ok()) return Fail(st);
  }
  if (seed < 0) return Fail(absl::InvalidArgumentError("--seed: must be >= 0"));
  o.datasets = SplitList(datasets);
  o.val_datasets = SplitList(val);
  o.jitter_m = jitter_mm / 1000;
  o.seed = uint64_t(seed);
  o.write = !dry_run;
  o.progress = !quiet;
  auto fit = FitGripper(o);
  if (!fit.ok()) return Fail(fit.status());
  PrintGripperScore("fit", fit->fit);
  for (const GripperScore& s : fit->val) PrintGripperScore("val", s);
  std::printf("gripper head: %dx%d crop, bias %.4f; %s\n", fit->head.crop_width,
              fit->head.crop_height, fit->head.bias,
              dry_run ? "dry run: model.json unchanged" : "model.json written");
  return 0;
}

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
  if (verb == "collect") return vicx::Collect(argc - 2, argv + 2);
  if (verb == "demo") return vicx::Demo(argc - 2, argv + 2);
  if (verb == "dataset" && argc >= 3 && std::string(argv[2]) == "verify") {
    return vicx::DatasetVerify(argc - 3, argv + 3);
  }
  if (verb == "eval-translation") return vicx::EvalTranslation(argc - 2, argv + 2);
  if (verb == "calibrate-gate") return vicx::CalibrateGateCommand(argc - 2, argv + 2);
  if (verb == "fit-gripper") return vicx::FitGripperCommand(argc - 2, argv + 2);
  if (verb == "eval") return vicx::EvalCommand(argc - 2, argv + 2);
  if (verb == "execute") return vicx::ExecuteCommand(argc - 2, argv + 2);
  if (verb == "translate") return vicx::TranslateCommand(argc - 2, argv + 2);
  if (verb == "bench") return vicx::BenchCommand(argc - 2, argv + 2);
  if (verb == "index" && argc >= 3) {
    const std::string sub = argv[2];
    if (sub == "build") return vicx::IndexBuild(argc - 3, argv + 3);
    if (sub == "add") return vicx::IndexAdd(argc - 3, argv + 3);
    if (sub == "info") return vicx::IndexInfo(argc - 3, argv + 3);
    if (sub == "ann") return vicx::IndexAnn(argc - 3, argv + 3);
  }
  std::fprintf(stderr, "vicx: unknown verb '%s'\n\n%s", verb.c_str(), vicx::kUsage);
  return 2;
}
