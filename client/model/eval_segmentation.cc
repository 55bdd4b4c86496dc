#include "client/model/eval_segmentation.h"

#include <chrono>
#include <map>
#include <memory>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_replace.h"
#include "client/loop/plan_degradation.h"
#include "client/loop/plan_translators.h"
#include "core/base/file_util.h"
#include "core/base/progress.h"
#include "core/base/rng.h"
#include "core/base/stats.h"
#include "core/base/status_macros.h"
#include "core/image/segment.h"
#include "core/segmenter/arm_segmenter.h"
#include "sim/embodiment.h"
#include "sim/expert_rollout.h"
#include "sim/task_registry.h"

namespace vicx {
namespace {

constexpr const char* kMethods[] = {"learned", "color-key", "background"};
constexpr int kNumMethods = 3;

struct Cell {
  double iou_sum[kNumMethods] = {0, 0, 0};
  int frames = 0;
  void Add(const double* iou) {
    for (int m = 0; m < kNumMethods; ++m) iou_sum[m] += iou[m];
    ++frames;
  }
  void Add(const Cell& c) {
    for (int m = 0; m < kNumMethods; ++m) iou_sum[m] += c.iou_sum[m];
    frames += c.frames;
  }
  double Mean(int m) const { return frames ? iou_sum[m] / frames : 0; }
};

// The task scenes: every task but the calibration sweeps, which exist only to cover the
// workspace with the arm's motion.
std::vector<std::string> SceneTasks(bool metaworld) {
  std::vector<std::string> out;
  for (const std::string& t : metaworld ? sim::MetaWorldTaskNames() : sim::AllTaskNames()) {
    if (t != "workspace-sweep" && t != "gripper-sweep") out.push_back(t);
  }
  return out;
}

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

absl::StatusOr<std::string> RunEvalSegmentation(const EvalSegmentationOptions& o) {
  if (o.segmenter_dir.empty()) return absl::InvalidArgumentError("--segmenter: required");
  if (o.seeds < 1 || o.seeds > 1000)
    return absl::InvalidArgumentError("--seeds: must be within 1..1000");
  if (o.frame_stride < 1 || o.frame_stride > 1000)
    return absl::InvalidArgumentError("--frame-stride: must be within 1..1000");
  if (o.background_threshold < 0 || o.background_threshold > 255)
    return absl::InvalidArgumentError("--background-threshold: must be within 0..255");
  VICX_ASSIGN_OR_RETURN(const DegradationProfile profile, NamedProfile(o.profile));
  auto loaded = ArmSegmenter::Load(o.segmenter_dir);
  if (!loaded.ok()) {
    return absl::Status(loaded.status().code(),
                        absl::StrCat("--segmenter: ", loaded.status().message()));
  }
  const ArmSegmenter& learned = **loaded;
  const bool metaworld = !o.scene_dir.empty();
  const std::vector<std::string> tasks = o.tasks.empty() ? SceneTasks(metaworld) : o.tasks;
  std::vector<sim::Embodiment> arms;
  for (const std::string& name : o.embodiments.empty()
                                     ? std::vector<std::string>{"canonical", "industrial"}
                                     : o.embodiments) {
    VICX_ASSIGN_OR_RETURN(sim::Embodiment e, sim::ParseEmbodiment(name));
    VICX_RETURN_IF_ERROR(sim::CheckSceneKind(e, metaworld, "--embodiments"));
    arms.push_back(e);
  }
  if (!o.examples_dir.empty()) VICX_RETURN_IF_ERROR(MakeDirs(o.examples_dir));
  RenderedSimCache sims(o.scene_dir, o.render);
  std::map<std::pair<std::string, std::string>, Cell> cells;  // (arm, task)
  std::vector<double> ms[kNumMethods];
  std::unique_ptr<Progress> progress;
  if (o.progress) {
    progress = std::make_unique<Progress>("eval-segmentation",
                                          int64_t(arms.size() * tasks.size()) * o.seeds, 0);
  }
  for (const sim::Embodiment arm : arms) {
    const std::string arm_name = sim::EmbodimentName(arm);
    const ColorKeySegmentation key = RobotColorKey(arm);
    for (const std::string& task : tasks) {
      VICX_ASSIGN_OR_RETURN(RenderedSim * sim, sims.Get(task, arm));
      Cell& cell = cells[{arm_name, task}];
      for (int s = 0; s < o.seeds; ++s) {
        const uint64_t seed = o.seed_start + uint64_t(s);
        BackgroundSegmentation plate;
        plate.threshold = o.background_threshold;
        int index = 0;
        const FrameSink sink = [&](const sim::Frame& f, const RobotState&) -> absl::Status {
          const int i = index++;
          if (i == 0) {
            // A robot-free view of the scene as it starts: what a user can photograph.
            VICX_RETURN_IF_ERROR(sim->renderer->RenderRgbWithoutRobot(
                sim->env->model(), sim->env->data(), &plate.background));
          }
          if (i % o.frame_stride != 0) return absl::OkStatus();
          Image rgb = f.rgb, truth = f.mask;
          Rng rng(SeedFor(seed * 100003 + uint64_t(i), task.c_str()));
          const CycleDegradation c = DrawCycle(profile, rng);
          DegradeFrame(profile, c, rng, &rgb, &truth);
          double iou[kNumMethods];
          const bool example = !o.examples_dir.empty() && s == 0 && i == 0;
          const std::string stem = JoinPath(
              o.examples_dir, absl::StrCat(absl::StrReplaceAll(arm_name, {{":", "-"}}), "_", task));
          if (example) {
            VICX_RETURN_IF_ERROR(WritePngAtomic(stem + "_frame.png", rgb));
            VICX_RETURN_IF_ERROR(WritePngAtomic(stem + "_truth.png", truth));
          }
          for (int m = 0; m < kNumMethods; ++m) {
            const auto t0 = std::chrono::steady_clock::now();
            absl::StatusOr<Image> mask = m == 0   ? learned.Mask(rgb)
                                         : m == 1 ? MaskByColorKey(rgb, key)
                                                  : MaskByBackground(rgb, plate);
            ms[m].push_back(MsSince(t0));
            VICX_RETURN_IF_ERROR(mask.status());
            iou[m] = MaskIoU(*mask, truth);
            if (example) {
              VICX_RETURN_IF_ERROR(
                  WritePngAtomic(absl::StrCat(stem, "_", kMethods[m], ".png"), *mask));
            }
          }
          cell.Add(iou);
          return absl::OkStatus();
        };
        VICX_RETURN_IF_ERROR(RunExpertRollout(*sim->env, *sim->renderer, seed, sink).status());
        if (progress) progress->Advance(1, index);
      }
    }
  }
  if (progress) progress->Finish();

  std::string md = absl::StrFormat(
      "## Segmentation: mask IoU of the robot pixels, %s degradations, seeds %d..%d, every "
      "%d-th frame\n\nlearned: %s (%s); color-key: the arm's own colours; background: "
      "difference from the robot-free scene at reset, threshold %d\n\n",
      o.profile, o.seed_start, o.seed_start + o.seeds - 1, o.frame_stride, o.segmenter_dir,
      learned.sha256().substr(0, 16), o.background_threshold);
  nlohmann::json report = {{"segmenter", o.segmenter_dir},
                           {"segmenter_id", learned.sha256()},
                           {"profile", o.profile},
                           {"seed_start", o.seed_start},
                           {"seeds", o.seeds},
                           {"frame_stride", o.frame_stride},
                           {"rows", nlohmann::json::array()}};
  auto row = [&](const std::string& arm, const std::string& label, const Cell& c) {
    absl::StrAppend(&md, absl::StrFormat("| %s | %s | %d | %.4f | %.4f | %.4f |\n", arm, label,
                                         c.frames, c.Mean(0), c.Mean(1), c.Mean(2)));
    nlohmann::json r = {{"embodiment", arm}, {"task", label}, {"frames", c.frames}};
    for (int m = 0; m < kNumMethods; ++m) r[kMethods[m]] = c.Mean(m);
    report["rows"].push_back(std::move(r));
  };
  absl::StrAppend(&md, "| arm | task | frames | learned | color-key | background |\n",
                  "|---|---|---:|---:|---:|---:|\n");
  for (const sim::Embodiment arm : arms) {
    const std::string arm_name = sim::EmbodimentName(arm);
    Cell all;
    for (const std::string& task : tasks) {
      const Cell& c = cells[{arm_name, task}];
      row(arm_name, task, c);
      all.Add(c);
    }
    row(arm_name, "*all*", all);
  }
  absl::StrAppend(&md, "\nMedian time per frame on one thread (ms): ");
  for (int m = 0; m < kNumMethods; ++m) {
    const double med = LinearQuantile(ms[m], 0.5);
    absl::StrAppend(&md, m ? ", " : "", kMethods[m], " ", absl::StrFormat("%.3f", med));
    report["median_ms"][kMethods[m]] = med;
  }
  absl::StrAppend(&md, "\n");
  if (!o.report_json.empty()) {
    VICX_RETURN_IF_ERROR(WriteFileAtomic(o.report_json, report.dump(1) + "\n"));
  }
  return md;
}

}  // namespace vicx
