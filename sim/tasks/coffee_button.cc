// coffee-button: push the red button on the front of a coffee machine; a mug stands under the
// spout as a distractor.
//
// Geometry, in the frame of `coffee_machine` (which stands on the table at its sampled position):
// - A tall column at the back (y -0.12 .. 0.04, z 0 .. 0.42) carries a head that overhangs the
//   mug, its front face at y -0.19 spanning z 0.26 .. 0.37.
// - `cmbutton` sits on that face: its site `buttonStart` is the face centre of the button,
//   (0, -0.22, 0.3), so the button sticks out 0.03 and `goal_slidey`'s full 0.03 travel along +y
//   brings it flush with the head, onto the target (0, -0.19, 0.3).
// - The expert holds the hand 0.07 below the button face, at z 0.23: the palm (hand z + 0.045 ..
//   + 0.12, front at hand y + 0.065) overlaps the button (z 0.278 .. 0.322) and pushes it, while
//   the open finger pads (z 0.185 .. 0.275, front at hand y + 0.053) pass above the mug and stay
//   short of the head even when the palm is against it.
// - The mug `obj` (free body, about 9 cm tall) stands on the table at (0, -0.22, 0), under the
//   spout and below the fingertips' path.
// Colliding parts of the round button and mug are inscribed boxes (hidden, group 3): box-box
// contacts give flat, steady support where cylinders would rest on a single rocking point. The
// machine's contacts and the button's limit are hard (solimp 0.99, priority) so that the hand,
// which the expert keeps driving forward after the press, stops at the head instead of sinking in.
#include "core/base/status_macros.h"
#include "sim/tasks/task_util.h"

namespace vicx::sim {
namespace {

class CoffeeButton : public Task {
 public:
  const TaskInfo& info() const override { return info_; }

  SceneParts Parts(const SceneStyle&) const override {
    return {"", R"(
<body name="coffee_machine" pos="0 0.85 0">
  <inertial pos="0 0 0.2" mass="5" diaginertia="0.1 0.1 0.1"/>
  <geom name="cm_column" class="obj" priority="1" solimp="0.99 0.999 0.001" type="box"
      pos="0 -0.04 0.21" size="0.1 0.08 0.21" rgba="0.18 0.18 0.2 1"/>
  <geom name="cm_head" class="obj" priority="1" solimp="0.99 0.999 0.001" type="box"
      pos="0 -0.155 0.315" size="0.095 0.035 0.055" rgba="0.18 0.18 0.2 1"/>
  <geom class="objvis" type="box" pos="0 -0.191 0.355" size="0.085 0.002 0.008"
      rgba="0.75 0.75 0.78 1"/>
  <geom class="objvis" type="cylinder" fromto="0 -0.19 0.3 0 -0.192 0.3" size="0.034"
      rgba="0.75 0.75 0.78 1"/>
  <geom class="objvis" type="box" pos="0 -0.17 0.001" size="0.09 0.1 0.001" rgba="0.3 0.3 0.32 1"/>
  <body name="cm_link" pos="0 0 0">
    <inertial pos="0 0 0" mass="0.1" diaginertia="0.0001 0.0001 0.0001"/>
    <geom class="objvis" type="cylinder" fromto="0 -0.175 0.26 0 -0.175 0.235" size="0.012"
        rgba="0.75 0.75 0.78 1"/>
    <site name="coffee_goal" pos="0 -0.22 0" size="0.01" rgba="0 1 0 1" group="5"/>
  </body>
  <body name="cmbutton" pos="0 -0.22 0.3">
    <inertial pos="0 0.015 0" mass="0.05" diaginertia="0.0001 0.0001 0.0001"/>
    <joint name="goal_slidey" type="slide" axis="0 1 0" range="0 0.03" stiffness="0.5" damping="0.5"
        limited="true" solimplimit="0.99 0.999 0.001"/>
    <geom name="cmbuttonGeom" class="obj" group="3" priority="1" solimp="0.99 0.999 0.001"
        type="box" pos="0 0.01 0" size="0.022 0.01 0.022"/>
    <geom class="objvis" type="cylinder" fromto="0 0 0 0 0.03 0" size="0.028"
        rgba="0.85 0.1 0.1 1"/>
    <site name="buttonStart" pos="0 0 0" size="0.005" rgba="1 0 0 1" group="5"/>
  </body>
</body>
<body name="obj" pos="0 0.63 0">
  <freejoint name="mugjoint"/>
  <geom name="mug" class="obj" group="3" type="box" pos="0 0 0.045" size="0.03 0.03 0.045"
      mass="0.3"/>
  <geom class="objvis" type="cylinder" pos="0 0 0.045" size="0.034 0.045" rgba="0.95 0.95 0.92 1"/>
  <geom class="objvis" type="cylinder" pos="0 0 0.0885" size="0.029 0.0015" rgba="0.3 0.18 0.1 1"/>
  <geom class="objvis" type="capsule" fromto="0.032 0 0.072 0.056 0 0.072" size="0.006"
      rgba="0.95 0.95 0.92 1"/>
  <geom class="objvis" type="capsule" fromto="0.056 0 0.072 0.056 0 0.025" size="0.006"
      rgba="0.95 0.95 0.92 1"/>
  <geom class="objvis" type="capsule" fromto="0.056 0 0.025 0.032 0 0.025" size="0.006"
      rgba="0.95 0.95 0.92 1"/>
</body>
)",
            R"(<contact>
  <exclude body1="coffee_machine" body2="cmbutton"/>
  <exclude body1="cm_link" body2="cmbutton"/>
</contact>)"};
  }

  absl::Status Bind(const mjModel* m) override {
    VICX_ASSIGN_OR_RETURN(machine_body_, FindId(m, mjOBJ_BODY, "coffee_machine"));
    VICX_ASSIGN_OR_RETURN(mug_body_, FindId(m, mjOBJ_BODY, "obj"));
    VICX_ASSIGN_OR_RETURN(button_joint_, FindId(m, mjOBJ_JOINT, "goal_slidey"));
    VICX_ASSIGN_OR_RETURN(button_site_, FindId(m, mjOBJ_SITE, "buttonStart"));
    // The mug's free joint is found through its body, so any joint name works.
    mug_joint_ = m->body_jntnum[mug_body_] > 0 ? m->body_jntadr[mug_body_] : -1;
    if (mug_joint_ < 0 || m->jnt_type[mug_joint_] != mjJNT_FREE) {
      return absl::InvalidArgumentError("coffee-button: body 'obj' has no free joint");
    }
    return absl::OkStatus();
  }

  void Reset(mjModel* m, mjData* d, Rng& rng) override {
    const Vec3 machine = UniformVec(rng, {-0.1, 0.8, 0}, {0.1, 0.9, 0});
    SetBodyPos(m, machine_body_, machine);
    SetJointQpos(m, d, button_joint_, 0);
    SetFreeJointPos(m, d, mug_joint_, Add(machine, {0, -0.22, 0}));
    target_ = Add(machine, {0, -0.19, 0.3});
  }

  bool Success(const SimView& v) const override {
    return std::abs(v.site_pos(button_site_)[1] - target_[1]) <= 0.02;
  }

  Action Expert(const SimView& v) const override {
    const Vec3 hand = v.hand();
    const Vec3 p = Add(v.site_pos(button_site_), {0, 0, -0.07});
    // Line up in x and z at the current depth, then drive through the button.
    if (std::hypot(hand[0] - p[0], hand[2] - p[2]) > 0.02) {
      return Move(hand, {p[0], hand[1], p[2]}, 10.0, -1.0);
    }
    return Move(hand, Add(p, {0, 0.2, 0}), 10.0, -1.0);
  }

  std::vector<double> params() const override { return {target_.begin(), target_.end()}; }
  absl::Status set_params(const std::vector<double>& p) override {
    return ParamsToVec(p, &target_);
  }

 private:
  TaskInfo info_{"coffee-button", "sawyer_xyz/sawyer_coffee.xml",
                 {0, 0.4, 0.2},   {-0.5, 0.40, 0.05},
                 {0.5, 1.0, 0.5}, false};
  int machine_body_ = -1, mug_body_ = -1, mug_joint_ = -1, button_joint_ = -1, button_site_ = -1;
  Vec3 target_{0, 0.66, 0.3};
};

}  // namespace

std::unique_ptr<Task> MakeCoffeeButton() { return std::make_unique<CoffeeButton>(); }

}  // namespace vicx::sim
