// reach (training): move the TCP to a random goal; a puck sits on the table as a distractor.
#include "absl/strings/str_format.h"
#include "core/base/status_macros.h"
#include "sim/tasks/task_util.h"

namespace vicx::sim {
namespace {

class Reach : public Task {
 public:
  const TaskInfo& info() const override { return info_; }

  SceneParts Parts(const SceneStyle&) const override {
    return {"", R"(
<body name="obj" pos="0 0.6 0.02">
  <freejoint name="objjoint"/>
  <geom name="objGeom" class="obj" type="cylinder" size="0.02 0.02" rgba="0.2 0.3 0.8 1" mass="0.1"/>
</body>
<site name="goal" pos="0 0.85 0.15" size="0.02" rgba="0.9 0.2 0.2 1" group="2"/>
)",
            ""};
  }

  absl::Status Bind(const mjModel* m) override {
    VICX_ASSIGN_OR_RETURN(obj_joint_, FindId(m, mjOBJ_JOINT, "objjoint"));
    VICX_ASSIGN_OR_RETURN(goal_site_, FindId(m, mjOBJ_SITE, "goal"));
    return absl::OkStatus();
  }

  void Reset(mjModel* m, mjData* d, Rng& rng) override {
    Vec3 puck, goal;
    do {
      puck = UniformVec(rng, {-0.1, 0.6, 0.02}, {0.1, 0.7, 0.02});
      goal = UniformVec(rng, {-0.1, 0.8, 0.05}, {0.1, 0.9, 0.3});
    } while (DistXY(puck, goal) < 0.15);
    goal_ = goal;
    SetFreeJointPos(m, d, obj_joint_, puck);
    SetSitePos(m, goal_site_, goal_);
  }

  bool Success(const SimView& v) const override { return Dist(v.tcp(), goal_) <= 0.05; }

  Action Expert(const SimView& v) const override { return Move(v.hand(), goal_, 5.0, 0.0); }

  std::vector<double> params() const override { return {goal_.begin(), goal_.end()}; }
  absl::Status set_params(const std::vector<double>& p) override { return ParamsToVec(p, &goal_); }

 private:
  TaskInfo info_{"reach",         "sawyer_xyz/sawyer_reach_v3.xml",
                 {0, 0.6, 0.2},   {-0.5, 0.40, 0.05},
                 {0.5, 1.0, 0.5}, true};
  int obj_joint_ = -1, goal_site_ = -1;
  Vec3 goal_{0, 0.85, 0.15};
};

}  // namespace

std::unique_ptr<Task> MakeReach() { return std::make_unique<Reach>(); }

}  // namespace vicx::sim
