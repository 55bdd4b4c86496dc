// door-close: push an open cabinet door shut.
//
// The door panel hangs on a vertical hinge at its left edge, door + (-0.15, -0.135, 0), and is
// 0.4 wide; closed it covers the cabinet front. The handle bar sits 0.35 along the panel and
// stands 6.5 cm proud of the hinge line on the robot side, so when closed it is exactly at the
// target door + (0.2, -0.2, 0). The reset opens the door by 90 degrees towards the robot (the
// panel then runs along -y with the handle facing -x, the side the hand comes from). The expert
// stops at handle + (0.03, 0.12, 0.1): 12 cm nearer the hinge than the handle and 10 cm above
// it, with the closed fingers 1 cm clear of the panel face, then drives towards the target, so
// the fingers and the palm sweep the panel shut; near closure the palm (which reaches 6.5 cm
// either side of the hand in y) presses the panel onto its stop.
#include <cmath>

#include "core/base/status_macros.h"
#include "sim/tasks/task_util.h"

namespace vicx::sim {
namespace {

class DoorClose : public Task {
 public:
  const TaskInfo& info() const override { return info_; }

  SceneParts Parts(const SceneStyle&) const override {
    return {"", R"(
<body name="door" pos="0 0.9 0.15">
  <inertial pos="0 0 0" mass="5" diaginertia="0.1 0.1 0.1"/>
  <geom name="cabinet" class="obj" type="box" pos="0.05 0.005 0.01" size="0.21 0.125 0.16"
        rgba="0.55 0.36 0.2 1"/>
  <geom class="objvis" type="box" pos="0.05 -0.121 0.01" size="0.18 0.001 0.13"
        rgba="0.15 0.09 0.05 1"/>
  <geom class="objvis" type="box" pos="0.05 0.005 0.172" size="0.215 0.13 0.006"
        rgba="0.45 0.28 0.15 1"/>
  <body name="door_link" pos="-0.15 -0.135 0">
    <joint name="doorjoint" type="hinge" axis="0 0 1" range="-2 0" damping="2" armature="0.02"
           limited="true"/>
    <inertial pos="0.2 0 0" mass="1" diaginertia="0.008 0.014 0.006"/>
    <geom name="door_panel" class="obj" type="box" pos="0.2 0 0" size="0.2 0.01 0.145"
          rgba="0.7 0.48 0.28 1"/>
    <geom class="objvis" type="box" pos="0.2 -0.0105 0" size="0.17 0.001 0.115"
          rgba="0.62 0.41 0.23 1"/>
    <geom class="objvis" type="cylinder" pos="0 0 0" size="0.012 0.14" rgba="0.5 0.5 0.5 1"/>
    <geom name="handle" class="obj" type="capsule" fromto="0.31 -0.065 0 0.39 -0.065 0"
          size="0.01" rgba="0.85 0.85 0.88 1"/>
    <geom class="obj" type="cylinder" fromto="0.315 -0.009 0 0.315 -0.058 0" size="0.007"
          rgba="0.85 0.85 0.88 1"/>
    <geom class="obj" type="cylinder" fromto="0.385 -0.009 0 0.385 -0.058 0" size="0.007"
          rgba="0.85 0.85 0.88 1"/>
  </body>
</body>
<site name="goal" pos="0.2 0.7 0.15" size="0.02" rgba="0.9 0.2 0.2 1" group="5"/>
)",
            ""};
  }

  absl::Status Bind(const mjModel* m) override {
    VICX_ASSIGN_OR_RETURN(door_body_, FindId(m, mjOBJ_BODY, "door"));
    VICX_ASSIGN_OR_RETURN(door_joint_, FindId(m, mjOBJ_JOINT, "doorjoint"));
    VICX_ASSIGN_OR_RETURN(handle_geom_, FindId(m, mjOBJ_GEOM, "handle"));
    VICX_ASSIGN_OR_RETURN(goal_site_, FindId(m, mjOBJ_SITE, "goal"));
    return absl::OkStatus();
  }

  void Reset(mjModel* m, mjData* d, Rng& rng) override {
    const Vec3 door = UniformVec(rng, {0, 0.85, 0.15}, {0.1, 0.95, 0.15});
    target_ = Add(door, {0.2, -0.2, 0});
    SetBodyPos(m, door_body_, door);
    SetJointQpos(m, d, door_joint_, -1.5708);
    SetSitePos(m, goal_site_, target_);
  }

  bool Success(const SimView& v) const override {
    return Dist(v.geom_pos(handle_geom_), target_) <= 0.08;
  }

  Action Expert(const SimView& v) const override {
    const Vec3 hand = v.hand();
    const Vec3 p = Add(v.geom_pos(handle_geom_), {0.05, 0.12, 0.1});
    Vec3 to;
    if (hand[0] > p[0]) {
      // Past the handle: rise over the door before coming back round to its open side.
      to = hand[2] < p[2] + 0.2 ? Vec3{hand[0], hand[1], p[2] + 0.25}
                                : Vec3{p[0] - 0.02, p[1], hand[2]};
    } else if (std::abs(hand[2] - p[2]) > 0.04) {
      to = Add(p, {-0.02, 0, 0});
    } else {
      to = target_;
    }
    return Move(hand, to, 25.0, 1.0);
  }

  std::vector<double> params() const override { return {target_.begin(), target_.end()}; }
  absl::Status set_params(const std::vector<double>& p) override {
    return ParamsToVec(p, &target_);
  }

 private:
  TaskInfo info_{"door-close",     "sawyer_xyz/sawyer_door_pull.xml",
                 {-0.5, 0.6, 0.2}, {-0.5, 0.40, 0.05},
                 {0.5, 1.0, 0.5},  false};
  int door_body_ = -1, door_joint_ = -1, handle_geom_ = -1, goal_site_ = -1;
  Vec3 target_{0.25, 0.7, 0.15};
};

}  // namespace

std::unique_ptr<Task> MakeDoorClose() { return std::make_unique<DoorClose>(); }

}  // namespace vicx::sim
