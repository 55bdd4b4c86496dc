// workspace-sweep and gripper-sweep (calibration, not manipulation tasks): the hand visits random
// waypoints that cover the whole working volume of the evaluation tasks, in an empty scene;
// workspace-sweep with the gripper open, gripper-sweep opening or closing it at random per leg.
//
// Why it exists: the paper's training split (reach, drawer-open, basketball) keeps the hand in
// x +-0.1, y 0.6-0.9, so a reference pool built from it holds no arm image near the start poses
// of button-press, coffee-button or the faucets (hand y 0.4) or door-close (hand x -0.5): the
// best possible retrieval is 7-17 cm off there. These episodes are the embodiment calibration a
// deployment records once, without any task, so every arm pose the evaluation reaches has
// references nearby. They carry no object, goal or task knowledge of the evaluation tasks.
//
// workspace-sweep's gripper stays open: at 224 px the fingers' opening barely shows in a whole
// arm image, so a random gripper command there made the opening unpredictable from the frames
// (held-out sweep frames: 0.28 mean abs error, kNN 0.28) and its loss drowned the position loss
// in training. gripper-sweep is the data for the model's gripper head instead (core/v2t/
// gripper_head.h), which reads the opening from a crop around the hand: it needs the same arm
// poses with the fingers both open and closed, and no object between them.
//
// The expert is stateless as the Task interface requires: the leg is chosen by the time elapsed
// since reset (each leg lasts kLegSteps env steps), and "success" means the last leg is done.
#include <algorithm>
#include <array>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "sim/env.h"
#include "sim/tasks/task_util.h"

namespace vicx::sim {
namespace {

constexpr int kLegs = 4;
constexpr int kLegSteps = 40;
// The union of the evaluation tasks' hand paths (their hand_init and object ranges), inside the
// env's hand limits.
constexpr Vec3 kLow{-0.5, 0.40, 0.05};
constexpr Vec3 kHigh{0.35, 0.95, 0.45};
constexpr double kGain = 10.0;

class WorkspaceSweep : public Task {
 public:
  explicit WorkspaceSweep(bool random_grip) : random_grip_(random_grip) {
    info_.name = random_grip ? "gripper-sweep" : "workspace-sweep";
  }

  const TaskInfo& info() const override { return info_; }

  SceneParts Parts(const SceneStyle&) const override { return {}; }

  absl::Status Bind(const mjModel*) override { return absl::OkStatus(); }

  void Reset(mjModel*, mjData* d, Rng& rng) override {
    t0_ = d->time;
    for (int k = 0; k < kLegs; ++k) {
      const Vec3 p = UniformVec(rng, kLow, kHigh);
      std::copy(p.begin(), p.end(), params_.begin() + 3 * k);
    }
    for (int k = 0; k < kLegs; ++k) grips_[k] = random_grip_ && rng.Uniform() < 0.5 ? 1.0 : -1.0;
  }

  bool Success(const SimView& v) const override { return StepsSinceReset(v) >= kLegs * kLegSteps; }

  Action Expert(const SimView& v) const override {
    const int k = std::min(StepsSinceReset(v) / kLegSteps, kLegs - 1);
    const Vec3 goal{params_[3 * k], params_[3 * k + 1], params_[3 * k + 2]};
    return Move(v.hand(), goal, kGain, grips_[k]);
  }

  std::vector<double> params() const override {
    std::vector<double> p(params_.begin(), params_.end());
    if (random_grip_) p.insert(p.end(), grips_.begin(), grips_.end());
    p.push_back(t0_);
    return p;
  }

  absl::Status set_params(const std::vector<double>& p) override {
    const size_t want = params_.size() + (random_grip_ ? grips_.size() : 0) + 1;
    if (p.size() != want) {
      return absl::InvalidArgumentError(
          absl::StrCat(info_.name, ": expected ", want, " task parameters, got ", p.size()));
    }
    std::copy(p.begin(), p.begin() + ptrdiff_t(params_.size()), params_.begin());
    if (random_grip_) {
      for (size_t k = 0; k < grips_.size(); ++k) {
        const double g = p[params_.size() + k];
        if (g != 1.0 && g != -1.0) {
          return absl::InvalidArgumentError(
              absl::StrCat(info_.name, ": task parameter ", params_.size() + k, " (leg ", k,
                           "'s gripper command) must be 1 or -1, got ", g));
        }
        grips_[k] = g;
      }
    }
    t0_ = p.back();
    return absl::OkStatus();
  }

 private:
  int StepsSinceReset(const SimView& v) const {
    return int(std::lround((v.d->time - t0_) / (kFrameSkip * v.m->opt.timestep)));
  }

  bool random_grip_;
  // On Meta-World's scenes the sweeps run in reach's file: the one with least in it (a puck
  // and an invisible goal), so the pool holds Meta-World's arm over its whole workspace.
  TaskInfo info_{
      .name = "", .metaworld_xml = "sawyer_xyz/sawyer_reach_v3.xml", .hand_init = {0, 0.6, 0.2}};
  std::array<double, 3 * kLegs> params_{};  // the waypoints
  std::array<double, kLegs> grips_{};       // per leg: -1 open, +1 close
  double t0_ = 0;
};

}  // namespace

std::unique_ptr<Task> MakeWorkspaceSweep() { return std::make_unique<WorkspaceSweep>(false); }
std::unique_ptr<Task> MakeGripperSweep() { return std::make_unique<WorkspaceSweep>(true); }

}  // namespace vicx::sim
