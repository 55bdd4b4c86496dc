// button-press-topdown: press a round red button on top of a box straight down with the closed
// gripper's fingertips.
//
// The layout is button-press's box turned on its back: `box` is rotated -90 degrees about x, so
// the box frame's -y (the button's face direction) is world +z and `btnbox_joint` (axis
// (0, -1, 0), pressed towards negative q) moves the button down. In world terms, with box centre b:
// - The housing stands on the table, z 0 .. b_z + 0.1 (0.215); `hole` is the centre of its top
//   face, b + (0, 0, 0.1), and is the press target.
// - The `button` body sits inside, 0.193 below its own face (obs = button + (0, 0, 0.193) is the
//   face centre). At rest the face stands 0.06 proud of the top; the full travel brings it flush.
// - The expert drives the hand body onto the face, so the fingertips (4.5 cm below the hand, the
//   closed pads about 3 cm apart) land on the face and keep pushing it down.
// The joint is vertical here, so the facts' weak spring (0.5 N/m) alone would let the button drop
// to the bottom of its travel under gravity: like a real push button, the spring is preloaded
// (springref 0.5) and holds the button against its upper stop with about 0.05 N.
// The colliding part of the button is a hidden square plate inscribed in the round cap, wide enough
// for both closed pads with the expert's lateral slack: box-box contacts give flat, steady support.
// The expert keeps driving the mocap down after the press, and the weld then pulls the fingers
// into whatever stops them; hard, priority contacts (solimp 0.99) and a hard joint limit keep them
// within millimetres of the housing instead of centimetres, so success holds after the press.
#include "core/status_macros.h"
#include "sim/tasks/task_util.h"

namespace vicx::sim {
namespace {

// Face of the button relative to its body, in world axes (the facts' observation offset).
constexpr double kFaceOffsetZ = 0.193;

class ButtonPressTopdown : public Task {
 public:
  const TaskInfo& info() const override { return info_; }

  // Geoms are written in the box frame: local x = world x, local -y = world up, local z = world y.
  SceneParts Parts(const SceneStyle&) const override {
    return {"", R"(
<body name="box" pos="0 0.85 0.115" quat="0.70710678 -0.70710678 0 0">
  <inertial pos="0 0 0" mass="2" diaginertia="0.02 0.02 0.02"/>
  <geom name="boxGeom" class="obj" priority="1" solimp="0.99 0.999 0.001" type="box"
      pos="0 0.0075 0" size="0.08 0.1075 0.08" rgba="0.85 0.78 0.25 1"/>
  <geom class="objvis" type="box" pos="0 0.111 0" size="0.083 0.004 0.083" rgba="0.25 0.25 0.28 1"/>
  <geom class="objvis" type="cylinder" fromto="0 -0.1 0 0 -0.104 0" size="0.045"
      rgba="0.25 0.25 0.28 1"/>
  <site name="hole" pos="0 -0.1 0" size="0.005" rgba="0 1 0 1" group="5"/>
  <body name="button" pos="0 0.033 0">
    <inertial pos="0 0 0" mass="0.02" diaginertia="0.00005 0.00005 0.00005"/>
    <joint name="btnbox_joint" type="slide" axis="0 -1 0" range="-0.06 0" stiffness="0.5"
        springref="0.5" damping="0.5" limited="true" solimplimit="0.99 0.999 0.001"/>
    <geom name="btnGeom" class="obj" group="3" priority="1" solimp="0.99 0.999 0.001" type="box"
        pos="0 -0.183 0" size="0.026 0.01 0.026"/>
    <geom class="objvis" type="cylinder" fromto="0 -0.193 0 0 -0.173 0" size="0.036"
        rgba="0.85 0.1 0.1 1"/>
    <geom class="objvis" type="cylinder" fromto="0 -0.173 0 0 -0.13 0" size="0.024"
        rgba="0.6 0.6 0.62 1"/>
    <site name="buttonStart" pos="0 -0.193 0" size="0.005" rgba="1 0 0 1" group="5"/>
  </body>
</body>
)",
            R"(<contact><exclude body1="box" body2="button"/></contact>)"};
  }

  absl::Status Bind(const mjModel* m) override {
    VICX_ASSIGN_OR_RETURN(box_body_, FindId(m, mjOBJ_BODY, "box"));
    VICX_ASSIGN_OR_RETURN(button_body_, FindId(m, mjOBJ_BODY, "button"));
    VICX_ASSIGN_OR_RETURN(button_joint_, FindId(m, mjOBJ_JOINT, "btnbox_joint"));
    VICX_ASSIGN_OR_RETURN(hole_site_, FindId(m, mjOBJ_SITE, "hole"));
    return absl::OkStatus();
  }

  void Reset(mjModel* m, mjData* d, Rng& rng) override {
    SetBodyPos(m, box_body_, UniformVec(rng, {-0.1, 0.8, 0.115}, {0.1, 0.9, 0.115}));
    SetJointQpos(m, d, button_joint_, 0);
    // The target is wherever the model puts `hole`, so Meta-World's own XML works too.
    mj_forward(m, d);
    const double* hole = d->site_xpos + 3 * hole_site_;
    target_ = {hole[0], hole[1], hole[2]};
  }

  bool Success(const SimView& v) const override {
    return std::abs(Obs(v)[2] - target_[2]) <= 0.024;
  }

  Action Expert(const SimView& v) const override {
    const Vec3 hand = v.hand(), button = Obs(v);
    // Hover 10 cm above the face until roughly over it, then drive the hand onto the face.
    const Vec3 to = DistXY(hand, button) > 0.04 ? Add(button, {0, 0, 0.1}) : button;
    return Move(hand, to, 25.0, 1.0);
  }

  std::vector<double> params() const override { return {target_.begin(), target_.end()}; }
  absl::Status set_params(const std::vector<double>& p) override {
    return ParamsToVec(p, &target_);
  }

 private:
  Vec3 Obs(const SimView& v) const { return Add(v.body_pos(button_body_), {0, 0, kFaceOffsetZ}); }

  TaskInfo info_{"button-press-topdown", "sawyer_xyz/sawyer_button_press_topdown.xml",
                 {0, 0.4, 0.2}, {-0.5, 0.40, 0.05}, {0.5, 1.0, 0.5}, false};
  int box_body_ = -1, button_body_ = -1, button_joint_ = -1, hole_site_ = -1;
  Vec3 target_{0, 0.85, 0.215};
};

}  // namespace

std::unique_ptr<Task> MakeButtonPressTopdown() { return std::make_unique<ButtonPressTopdown>(); }

}  // namespace vicx::sim
