// `vicx collect`, `vicx demo`, `vicx dataset verify`: flags -> client/data/ and core/data/.
#include <cstdio>
#include <string>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "client/data/collect.h"
#include "client/data/demo.h"
#include "client/tools/cli.h"
#include "core/base/file_util.h"
#include "core/data/dataset.h"
#include "sim/embodiment.h"

namespace vicx {
namespace {

absl::Status CheckSize(int64_t width, int64_t height) {
  if (width < 16 || height < 16 || width > kMaxFrameSide || height > kMaxFrameSide) {
    return absl::InvalidArgumentError(
        absl::StrCat("--width/--height: must be within 16..", kMaxFrameSide));
  }
  return absl::OkStatus();
}

}  // namespace

int CollectCommand(int argc, char** argv) {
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
  std::string embodiment;
  f.String("embodiment", &embodiment,
           absl::StrCat(kEmbodimentHelp,
                        "; comma-separated for several: each seed's rollout in each arm"));
  f.Int("seed-start", &seed, "seed of each task's first episode; episode i uses seed-start + i");
  f.Int("width", &width, "frame width in pixels");
  f.Int("height", &height, "frame height in pixels");
  f.String("camera", &o.camera, "camera name");
  f.Bool("rgb", &o.rgb, "also store the full RGB frames");
  f.Bool("masks", &o.masks,
         "store each frame's robot mask from the renderer (--no-masks: as datasets from before "
         "masks, which resume only so)");
  f.Int("workers", &workers, "parallel worker processes");
  f.String("gl", &o.gl, "offscreen GL backend: osmesa or egl");
  f.String("scene-dir", &o.scene_dir, kSceneDirHelp);
  f.Int("max-new-episodes", &max_new, "stop after this many new episodes (-1: no limit)");
  f.Bool("quiet", &quiet, "no progress bar");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  auto parsed = ParseTaskCounts(tasks, episodes);
  if (!parsed.ok()) return Fail(parsed.status());
  std::vector<std::string> arms;
  const std::vector<std::string> names =
      embodiment.empty() ? std::vector<std::string>{""} : SplitList(embodiment);
  for (const std::string& name : names) {
    auto emb = sim::ResolveEmbodiment(name, !o.scene_dir.empty(), "--embodiment");
    if (!emb.ok()) return Fail(emb.status());
    arms.push_back(sim::EmbodimentName(*emb));
  }
  o.embodiment = absl::StrJoin(arms, ",");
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

int DemoCommand(int argc, char** argv) {
  DemoOptions o;
  std::string tasks = "all", embodiments;
  int64_t seed = 0, width = o.width, height = o.height;
  FlagSet f("vicx demo",
            "Runs one scripted-expert episode per task and writes MP4 videos of the\n"
            "RGB frames beside the arm-only frames, plus PNG contact strips.");
  f.String("out", &o.out_dir, "output directory");
  f.String("tasks", &tasks, "comma-separated task names, or 'all'");
  f.String("embodiment", &embodiments,
           absl::StrCat(kEmbodimentHelp, "; comma-separated for several"));
  f.Int("seed", &seed, "episode seed");
  f.Int("width", &width, "frame width in pixels");
  f.Int("height", &height, "frame height in pixels");
  f.String("camera", &o.camera, "camera name");
  f.String("gl", &o.gl, "offscreen GL backend: osmesa or egl");
  f.String("scene-dir", &o.scene_dir, kSceneDirHelp);
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (tasks != "all") {
    o.tasks = SplitList(tasks);
    if (o.tasks.empty()) return Fail(absl::InvalidArgumentError("--tasks: no task given"));
  }
  o.embodiments = SplitList(embodiments);
  if (o.embodiments.empty()) {
    o.embodiments = {sim::EmbodimentName(sim::DefaultEmbodiment(!o.scene_dir.empty()))};
  }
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

namespace {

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

}  // namespace

int DatasetCommand(int argc, char** argv) {
  if (argc >= 1 && std::string(argv[0]) == "verify") return DatasetVerify(argc - 1, argv + 1);
  return Fail(absl::InvalidArgumentError("dataset: the only sub-verb is `vicx dataset verify`"));
}

}  // namespace vicx
