// button-press and button-press-topdown: push a round red button into a box, from the front
// along +y or from above straight down. The two share one rig (a `box` housing with a `button` on
// the slide `btnbox_joint`, pressed until it reaches the site `hole`), so binding, reset and
// params live in a shared base; each task keeps its own MJCF, criterion and expert, because the
// geometry, masses and spring differ in more than the box's orientation.
//
// In both, the expert keeps driving the mocap after the press, and the weld then pulls the hand
// into whatever stops it; hard, priority contacts (solimp 0.99) and a hard joint limit keep it
// within millimetres of the housing instead of centimetres, so success holds after the press.
#include <cmath>
#include <utility>

#include "core/base/status_macros.h"
#include "sim/tasks/task_util.h"

namespace vicx::sim {
namespace {

// button-press: the button sticks out of the front of a box on the table and is pushed
// straight in along +y.
//
// Geometry, derived from the facts sheet's numbers (box centre b, everything in metres):
// - The housing spans b_y - 0.1 .. b_y + 0.1 and sits on the table (z 0 .. 0.23, so its centre is
//   at the sampled z 0.115). Its front face holds the site `hole` at b + (0, -0.1, 0), which is the
//   press target.
// - The `button` body sits inside the housing, 0.193 behind its own face (obs = button +
//   (0, -0.193, 0) is therefore the face centre). At rest the face sticks out 0.06 in front of the
//   housing; the full 0.06 travel of `btnbox_joint` brings it flush with the housing, onto `hole`.
// - The expert drives the hand to the face height minus 0.07, which the hand z clip turns into
//   z 0.05: the palm (hand z + 0.045 .. + 0.12, front at hand y + 0.065) then overlaps the face
//   (z 0.09 .. 0.14) and pushes it; the finger pads (front at hand y + 0.053) trail the palm and
//   never reach the housing.
// The colliding part of the button is a hidden square plate inscribed in the round cap: box-box
// contacts give a flat, steady push where a cylinder cap would rest on one rocking contact point.
constexpr char kFrontXml[] = R"(
<body name="box" pos="0 0.875 0.115">
  <inertial pos="0 0 0" mass="2" diaginertia="0.02 0.02 0.02"/>
  <geom name="boxGeom" class="obj" priority="1" solimp="0.99 0.999 0.001" type="box"
      size="0.09 0.1 0.115" rgba="0.85 0.78 0.25 1"/>
  <geom class="objvis" type="box" pos="0 0 0.117" size="0.092 0.102 0.004" rgba="0.25 0.25 0.28 1"/>
  <geom class="objvis" type="cylinder" fromto="0 -0.1 0 0 -0.104 0" size="0.042"
      rgba="0.25 0.25 0.28 1"/>
  <site name="hole" pos="0 -0.1 0" size="0.005" rgba="0 1 0 1" group="5"/>
  <body name="button" pos="0 0.033 0">
    <inertial pos="0 0 0" mass="0.05" diaginertia="0.0001 0.0001 0.0001"/>
    <joint name="btnbox_joint" type="slide" axis="0 -1 0" range="-0.06 0" stiffness="0.5"
        damping="0.5" limited="true" solimplimit="0.99 0.999 0.001"/>
    <geom name="btnGeom" class="obj" group="3" priority="1" solimp="0.99 0.999 0.001" type="box"
        pos="0 -0.183 0" size="0.024 0.01 0.024"/>
    <geom class="objvis" type="cylinder" fromto="0 -0.193 0 0 -0.173 0" size="0.033"
        rgba="0.85 0.1 0.1 1"/>
    <geom class="objvis" type="cylinder" fromto="0 -0.173 0 0 -0.13 0" size="0.022"
        rgba="0.6 0.6 0.62 1"/>
    <site name="buttonStart" pos="0 -0.193 0" size="0.005" rgba="1 0 0 1" group="5"/>
  </body>
</body>
)";

// button-press-topdown: the button sits on top of the box and is pressed straight down with
// the closed gripper's fingertips.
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
// Geoms are written in the box frame: local x = world x, local -y = world up, local z = world y.
constexpr char kTopdownXml[] = R"(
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
)";

// The box with its button. The target is wherever the model puts `hole`, so Meta-World's own XML
// works too.
class ButtonBox : public Task {
 public:
  const TaskInfo& info() const override { return info_; }

  SceneParts Parts(const SceneStyle&) const override {
    return {"", xml_, R"(<contact><exclude body1="box" body2="button"/></contact>)"};
  }

  absl::Status Bind(const mjModel* m) override {
    VICX_ASSIGN_OR_RETURN(box_body_, FindId(m, mjOBJ_BODY, "box"));
    VICX_ASSIGN_OR_RETURN(button_body_, FindId(m, mjOBJ_BODY, "button"));
    VICX_ASSIGN_OR_RETURN(button_joint_, FindId(m, mjOBJ_JOINT, "btnbox_joint"));
    VICX_ASSIGN_OR_RETURN(hole_site_, FindId(m, mjOBJ_SITE, "hole"));
    return absl::OkStatus();
  }

  void Reset(mjModel* m, mjData* d, Rng& rng) override {
    SetBodyPos(m, box_body_, UniformVec(rng, box_lo_, box_hi_));
    SetJointQpos(m, d, button_joint_, 0);
    mj_forward(m, d);
    const double* hole = d->site_xpos + 3 * hole_site_;
    target_ = {hole[0], hole[1], hole[2]};
  }

  std::vector<double> params() const override { return {target_.begin(), target_.end()}; }
  absl::Status set_params(const std::vector<double>& p) override {
    return ParamsToVec(p, &target_);
  }

 protected:
  // `face_offset` is the button's face relative to its body, in world axes (the facts'
  // observation offset); the box centre is sampled in [box_lo, box_hi].
  ButtonBox(TaskInfo info, const char* xml, const Vec3& box_lo, const Vec3& box_hi,
            const Vec3& face_offset, const Vec3& default_target)
      : info_(std::move(info)),
        xml_(xml),
        box_lo_(box_lo),
        box_hi_(box_hi),
        face_offset_(face_offset),
        target_(default_target) {}

  // The centre of the button's face.
  Vec3 Obs(const SimView& v) const { return Add(v.body_pos(button_body_), face_offset_); }
  const Vec3& target() const { return target_; }

 private:
  TaskInfo info_;
  const char* xml_;
  Vec3 box_lo_, box_hi_, face_offset_;
  int box_body_ = -1, button_body_ = -1, button_joint_ = -1, hole_site_ = -1;
  Vec3 target_;
};

class ButtonPress : public ButtonBox {
 public:
  ButtonPress()
      : ButtonBox({"button-press",
                   "sawyer_xyz/sawyer_button_press.xml",
                   {0, 0.4, 0.2},
                   {-0.5, 0.40, 0.05},
                   {0.5, 1.0, 0.5},
                   false},
                  kFrontXml, {-0.1, 0.85, 0.115}, {0.1, 0.9, 0.115}, {0, -0.193, 0},
                  {0, 0.775, 0.115}) {}

  bool Success(const SimView& v) const override {
    return std::abs(Obs(v)[1] - target()[1]) <= 0.02;
  }

  Action Expert(const SimView& v) const override {
    const Vec3 hand = v.hand();
    const Vec3 p = Add(Obs(v), {0, 0, -0.07});
    // Line up in x and z first, backing off in y, then push through the face.
    if (std::abs(hand[0] - p[0]) > 0.02 || std::abs(hand[2] - p[2]) > 0.02) {
      return Move(hand, {p[0], hand[1] - 0.1, p[2]}, 25.0, 0.0);
    }
    return Move(hand, {p[0], p[1] + 0.02, p[2]}, 25.0, 0.0);
  }
};

class ButtonPressTopdown : public ButtonBox {
 public:
  ButtonPressTopdown()
      : ButtonBox({"button-press-topdown",
                   "sawyer_xyz/sawyer_button_press_topdown.xml",
                   {0, 0.4, 0.2},
                   {-0.5, 0.40, 0.05},
                   {0.5, 1.0, 0.5},
                   false},
                  kTopdownXml, {-0.1, 0.8, 0.115}, {0.1, 0.9, 0.115}, {0, 0, 0.193},
                  {0, 0.85, 0.215}) {}

  bool Success(const SimView& v) const override {
    return std::abs(Obs(v)[2] - target()[2]) <= 0.024;
  }

  Action Expert(const SimView& v) const override {
    const Vec3 hand = v.hand(), button = Obs(v);
    // Hover 10 cm above the face until roughly over it, then drive the hand onto the face.
    const Vec3 to = DistXY(hand, button) > 0.04 ? Add(button, {0, 0, 0.1}) : button;
    return Move(hand, to, 25.0, 1.0);
  }
};

}  // namespace

std::unique_ptr<Task> MakeButtonPress() { return std::make_unique<ButtonPress>(); }
std::unique_ptr<Task> MakeButtonPressTopdown() { return std::make_unique<ButtonPressTopdown>(); }

}  // namespace vicx::sim
