// drawer-open (training) and drawer-close: pull a green cabinet's drawer toward the robot, or
// push it shut, by its white handle. Both use one Meta-World model, so the scene, binding and
// reset live in a shared base; each task adds its own expert.
//
// Geometry, in the `drawer` (cabinet) frame: the cabinet is an open-fronted green box
// (x +-0.125, y -0.11..0.09, z 0..0.155); `drawer_link` slides along y from (0, -0.025, 0.08),
// its origin placed so that origin + (0, -0.16, 0) is the centre of the white handle bar
// (z 0.08), which stands 7.5 cm proud of the drawer front. The drawer_link height and y offset
// are chosen so that one model serves both tasks: open succeeds from slide -0.147 (range -0.16)
// and close up to slide -0.026 (range 0), with the facts' targets (open: drawer +
// (0, -0.36, 0.09); close: drawer + (0, -0.16, 0.09)).
//
// drawer-open: obs is the bar's centre. The stand-off leaves room for the open gripper's back
// finger (hand y + 0.05) between bar and front panel, and for the palm's edge (hand y + 0.065) in
// front of the cabinet while the hand descends onto the bar.
//
// drawer-close: the drawer starts pulled out to -0.15. obs sits 5 cm above the bar, so the
// expert's push height (obs - 2 cm) puts the closed fingers (hand z -+0.045) across the bar with
// the palm above it. Success (|obs - target| <= 0.065) holds from slide -0.026 to fully shut.
#include <cmath>

#include "core/base/status_macros.h"
#include "sim/tasks/task_util.h"

namespace vicx::sim {
namespace {

constexpr char kDrawerXml[] = R"(
<body name="drawer" pos="0 0.9 0">
  <inertial pos="0 0 0.08" mass="5" diaginertia="0.05 0.05 0.05"/>
  <geom name="cabinet_bottom" class="obj" type="box" pos="0 -0.01 0.01" size="0.125 0.1 0.01" rgba="0.18 0.5 0.28 1"/>
  <geom name="cabinet_top" class="obj" type="box" pos="0 -0.01 0.1475" size="0.125 0.1 0.0075" rgba="0.18 0.5 0.28 1"/>
  <geom name="cabinet_left" class="obj" type="box" pos="-0.1175 -0.01 0.08" size="0.0075 0.1 0.06" rgba="0.18 0.5 0.28 1"/>
  <geom name="cabinet_right" class="obj" type="box" pos="0.1175 -0.01 0.08" size="0.0075 0.1 0.06" rgba="0.18 0.5 0.28 1"/>
  <geom name="cabinet_back" class="obj" type="box" pos="0 0.08 0.08" size="0.11 0.01 0.06" rgba="0.18 0.5 0.28 1"/>
  <body name="drawer_link" pos="0 -0.025 0.08">
    <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
    <joint name="goal_slidey" type="slide" axis="0 1 0" range="-0.16 0" damping="10" limited="true"/>
    <geom name="drawer_front" class="obj" type="box" pos="0 -0.08 0" size="0.108 0.005 0.05" rgba="0.25 0.62 0.36 1"/>
    <geom class="obj" type="box" pos="0 0.01 -0.045" size="0.1 0.085 0.005" rgba="0.22 0.56 0.32 1"/>
    <geom class="obj" type="box" pos="-0.095 0.01 -0.01" size="0.005 0.085 0.035" rgba="0.22 0.56 0.32 1"/>
    <geom class="obj" type="box" pos="0.095 0.01 -0.01" size="0.005 0.085 0.035" rgba="0.22 0.56 0.32 1"/>
    <geom class="obj" type="box" pos="0 0.09 -0.01" size="0.1 0.005 0.035" rgba="0.22 0.56 0.32 1"/>
    <geom name="objGeom" class="obj" type="capsule" pos="0 -0.16 0" zaxis="1 0 0" size="0.012 0.06" rgba="0.95 0.95 0.95 1"/>
    <geom class="obj" type="box" pos="-0.05 -0.1165 0" size="0.008 0.0315 0.008" rgba="0.95 0.95 0.95 1"/>
    <geom class="obj" type="box" pos="0.05 -0.1165 0" size="0.008 0.0315 0.008" rgba="0.95 0.95 0.95 1"/>
  </body>
</body>
<site name="goal" pos="0 0.54 0.09" size="0.02" rgba="0.9 0.2 0.2 1" group="2"/>
)";

// What the two tasks set differently, apart from their experts.
struct DrawerSpec {
  const char* name;
  bool training;
  double start_slide;   // goal_slidey at reset
  Vec3 target_offset;   // target relative to the cabinet
  Vec3 default_target;  // before the first reset, for the cabinet at its XML position
  double obs_z;         // height of obs above the handle bar's centre
  double success_dist;
};

constexpr DrawerSpec kOpenSpec{.name = "drawer-open",
                               .training = true,
                               .start_slide = 0.0,
                               .target_offset = {0, -0.36, 0.09},
                               .default_target = {0, 0.54, 0.09},
                               .obs_z = 0.0,
                               .success_dist = 0.03};
constexpr DrawerSpec kCloseSpec{.name = "drawer-close",
                                .training = false,
                                .start_slide = -0.15,  // starts pulled out
                                .target_offset = {0, -0.16, 0.09},
                                .default_target = {0, 0.74, 0.09},
                                .obs_z = 0.05,
                                // Meta-World's TARGET_RADIUS (0.05) + 0.015; the class's own
                                // _TARGET_RADIUS (0.04) is not what its success test reads.
                                .success_dist = 0.065};

class Drawer : public Task {
 public:
  explicit Drawer(const DrawerSpec& spec)
      : spec_(spec),
        info_{spec.name,       "sawyer_xyz/sawyer_drawer.xml",
              {0, 0.6, 0.2},   {-0.5, 0.40, 0.05},
              {0.5, 1.0, 0.5}, spec.training},
        target_(spec.default_target) {}

  const TaskInfo& info() const override { return info_; }

  // The cabinet is welded to the world, where MuJoCo's parent-child filter does not apply, so
  // the sliding drawer would rub on it; the slide joint alone guides it.
  SceneParts Parts(const SceneStyle&) const override {
    return {"", kDrawerXml, R"(<contact><exclude body1="drawer" body2="drawer_link"/></contact>)"};
  }

  absl::Status Bind(const mjModel* m) override {
    VICX_ASSIGN_OR_RETURN(drawer_body_, FindId(m, mjOBJ_BODY, "drawer"));
    VICX_ASSIGN_OR_RETURN(link_body_, FindId(m, mjOBJ_BODY, "drawer_link"));
    VICX_ASSIGN_OR_RETURN(slide_joint_, FindId(m, mjOBJ_JOINT, "goal_slidey"));
    VICX_ASSIGN_OR_RETURN(goal_site_, FindId(m, mjOBJ_SITE, "goal"));
    return absl::OkStatus();
  }

  void Reset(mjModel* m, mjData* d, Rng& rng) override {
    const Vec3 drawer = UniformVec(rng, {-0.1, 0.9, 0.0}, {0.1, 0.9, 0.0});
    SetBodyPos(m, drawer_body_, drawer);
    SetJointQpos(m, d, slide_joint_, spec_.start_slide);
    target_ = Add(drawer, spec_.target_offset);
    SetSitePos(m, goal_site_, target_);
  }

  bool Success(const SimView& v) const override {
    return Dist(Obs(v), target_) <= spec_.success_dist;
  }

  std::vector<double> params() const override { return {target_.begin(), target_.end()}; }
  absl::Status set_params(const std::vector<double>& p) override {
    return ParamsToVec(p, &target_);
  }

 protected:
  // Meta-World's get_body_com is the body's frame origin (xpos), not its centre of mass: in its
  // scene the two are 6 cm apart, as the collision geoms alone set the link's inertia.
  Vec3 Obs(const SimView& v) const {
    const double* c = v.d->xpos + 3 * link_body_;
    return {c[0], c[1] - 0.16, c[2] + spec_.obs_z};
  }

 private:
  DrawerSpec spec_;
  TaskInfo info_;
  int drawer_body_ = -1, link_body_ = -1, slide_joint_ = -1, goal_site_ = -1;
  Vec3 target_;
};

class DrawerOpen : public Drawer {
 public:
  DrawerOpen() : Drawer(kOpenSpec) {}

  // Comes down onto the handle with the gripper open and pulls it out.
  Action Expert(const SimView& v) const override {
    const Vec3 hand = v.hand();
    const Vec3 p = Add(Obs(v), {0, 0, -0.02});
    if (DistXY(hand, p) > 0.06) return Move(hand, Add(p, {0, 0, 0.3}), 4.0, -1.0);
    if (std::abs(hand[2] - p[2]) > 0.04) return Move(hand, p, 4.0, -1.0);
    return Move(hand, Add(p, {0, -0.06, 0}), 50.0, -1.0);
  }
};

class DrawerClose : public Drawer {
 public:
  DrawerClose() : Drawer(kCloseSpec) {}

  // Comes down in front of the handle and pushes it home with the closed gripper.
  Action Expert(const SimView& v) const override {
    const Vec3 hand = v.hand();
    const Vec3 p = Add(Obs(v), {0, 0, -0.02});
    if (hand[1] > p[1]) {
      if (hand[2] < p[2] + 0.23) return Move(hand, {hand[0], hand[1], p[2] + 0.5}, 25.0, 1.0);
      return Move(hand, Add(p, {0, -0.075, 0.23}), 25.0, 1.0);
    }
    if (std::abs(hand[2] - p[2]) > 0.04) return Move(hand, Add(p, {0, -0.075, 0}), 25.0, 1.0);
    return Move(hand, p, 25.0, 1.0);
  }
};

}  // namespace

std::unique_ptr<Task> MakeDrawerOpen() { return std::make_unique<DrawerOpen>(); }
std::unique_ptr<Task> MakeDrawerClose() { return std::make_unique<DrawerClose>(); }

}  // namespace vicx::sim
