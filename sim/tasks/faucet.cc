// faucet-open and faucet-close: swing a faucet's lever handle a quarter turn anticlockwise
// (open) or clockwise (close), seen from above. One class serves both because they share the
// faucet, the binding and the expert, and differ only in the side of the bar that is pushed.
//
// The faucet is a base plate and column with a spout pointing away from the robot; the lever
// (body faucet_link2, hinge knob_Joint_1 at z 0.124) is a horizontal bar 0.185 long that starts
// pointing at the robot (-y) and turns +-90 degrees. The sites handleStartOpen/Close sit on the
// bar's -x and +x side faces at radius 0.175, on its centre line (obs = site - 1 cm is still on
// the bar, which is 2.2 cm tall). The expert lowers the hand to obs + (-+0.04, 0, 0.03): the
// closed fingers then stand 2.5 cm clear of the pushed face with the pads spanning the bar's
// height (the palm is above it), and pushing towards +-x swings the lever until its tip points
// that way, at the goal base + (+-0.175, 0, 0.125).

#include <cmath>

#include "core/base/status_macros.h"
#include "sim/tasks/task_util.h"

namespace vicx::sim {
namespace {

constexpr char kFaucetXml[] = R"(
<body name="faucetBase" pos="0 0.8 0">
  <inertial pos="0 0 0.05" mass="2" diaginertia="0.01 0.01 0.01"/>
  <geom class="obj" type="cylinder" pos="0 0 0.01" size="0.055 0.01" rgba="0.55 0.56 0.6 1"/>
  <geom class="obj" type="cylinder" pos="0 0 0.065" size="0.025 0.045" rgba="0.75 0.76 0.8 1"/>
  <geom class="obj" type="capsule" fromto="0 0.02 0.09 0 0.11 0.09" size="0.012"
        rgba="0.75 0.76 0.8 1"/>
  <geom class="obj" type="capsule" fromto="0 0.11 0.09 0 0.11 0.06" size="0.012"
        rgba="0.75 0.76 0.8 1"/>
  <site name="goal_open" pos="0.175 0 0.125" size="0.01" rgba="0.2 0.8 0.2 0" group="5"/>
  <site name="goal_close" pos="-0.175 0 0.125" size="0.01" rgba="0.8 0.2 0.2 0" group="5"/>
  <body name="faucet_link2" pos="0 0 0.124">
    <joint name="knob_Joint_1" type="hinge" axis="0 0 1" range="-1.57 1.57" damping="0.3"
           armature="0.002" limited="true"/>
    <inertial pos="0 -0.08 0" mass="0.1" diaginertia="0.0003 0.00002 0.0003"/>
    <geom class="obj" type="cylinder" size="0.03 0.014" rgba="0.2 0.35 0.8 1"/>
    <geom name="faucet_handle" class="obj" type="box" pos="0 -0.1 0" size="0.011 0.085 0.011"
          rgba="0.2 0.35 0.8 1"/>
    <geom class="obj" type="cylinder" pos="0 -0.185 0" size="0.014 0.013"
          rgba="0.85 0.85 0.9 1"/>
    <site name="handleStartOpen" pos="-0.011 -0.175 0" size="0.005" rgba="1 1 1 0"
          group="5"/>
    <site name="handleStartClose" pos="0.011 -0.175 0" size="0.005" rgba="1 1 1 0"
          group="5"/>
  </body>
</body>
)";

// Everything that differs between the two tasks, kept in one place so the differences stay
// visible.
struct Direction {
  const char* name;
  const char* handle_site;  // on the face of the bar that the fingers push
  double side;              // +1: the lever swings towards +x (open), -1: towards -x (close)
  double base_half_x;       // the base's x is sampled in +-base_half_x
  // faucet-open judges where the fingers push, faucet-close the handle site itself: the two
  // criteria differ this way in metaworld-facts.md (as in Meta-World).
  bool success_at_push_point;
};

constexpr Direction kOpen{.name = "faucet-open",
                          .handle_site = "handleStartOpen",
                          .side = 1.0,
                          .base_half_x = 0.05,
                          .success_at_push_point = true};
constexpr Direction kClose{.name = "faucet-close",
                           .handle_site = "handleStartClose",
                           .side = -1.0,
                           .base_half_x = 0.1,
                           .success_at_push_point = false};

class Faucet : public Task {
 public:
  explicit Faucet(const Direction& dir)
      : dir_(dir),
        info_{dir.name,        "sawyer_xyz/sawyer_faucet.xml",
              {0, 0.4, 0.2},   {-0.5, 0.40, -0.15},
              {0.5, 1.0, 0.5}, false},
        target_{dir.side * 0.175, 0.825, 0.125} {}

  const TaskInfo& info() const override { return info_; }

  SceneParts Parts(const SceneStyle&) const override { return {"", kFaucetXml, ""}; }

  absl::Status Bind(const mjModel* m) override {
    VICX_ASSIGN_OR_RETURN(base_body_, FindId(m, mjOBJ_BODY, "faucetBase"));
    VICX_ASSIGN_OR_RETURN(handle_site_, FindId(m, mjOBJ_SITE, dir_.handle_site));
    VICX_ASSIGN_OR_RETURN(knob_joint_, FindId(m, mjOBJ_JOINT, "knob_Joint_1"));
    return absl::OkStatus();
  }

  void Reset(mjModel* m, mjData* d, Rng& rng) override {
    const Vec3 base = UniformVec(rng, {-dir_.base_half_x, 0.8, 0}, {dir_.base_half_x, 0.85, 0});
    target_ = Add(base, {dir_.side * 0.175, 0, 0.125});
    SetBodyPos(m, base_body_, base);
    SetJointQpos(m, d, knob_joint_, 0);
  }

  bool Success(const SimView& v) const override {
    return Dist(dir_.success_at_push_point ? PushPoint(v) : Obs(v), target_) <= 0.07;
  }

  Action Expert(const SimView& v) const override {
    const Vec3 hand = v.hand();
    const Vec3 p = PushPoint(v);
    Vec3 to;
    if (DistXY(hand, p) > 0.04) {
      to = Add(p, {0, 0, 0.1});
    } else if (std::abs(hand[2] - p[2]) > 0.04) {
      to = p;
    } else {
      to = Add(p, {dir_.side * 0.1, 0.05, 0});
    }
    return Move(hand, to, 25.0, 1.0);
  }

  std::vector<double> params() const override { return {target_.begin(), target_.end()}; }
  absl::Status set_params(const std::vector<double>& p) override {
    return ParamsToVec(p, &target_);
  }

 private:
  Vec3 Obs(const SimView& v) const { return Add(v.site_pos(handle_site_), {0, 0, -0.01}); }
  // Just off the pushed face, so the closed fingers stand clear of the bar on the way down.
  Vec3 PushPoint(const SimView& v) const { return Add(Obs(v), {-dir_.side * 0.04, 0, 0.03}); }

  Direction dir_;
  TaskInfo info_;
  int base_body_ = -1, handle_site_ = -1, knob_joint_ = -1;
  Vec3 target_;
};

}  // namespace

std::unique_ptr<Task> MakeFaucetOpen() { return std::make_unique<Faucet>(kOpen); }
std::unique_ptr<Task> MakeFaucetClose() { return std::make_unique<Faucet>(kClose); }

}  // namespace vicx::sim
