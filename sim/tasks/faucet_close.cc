// faucet-close: swing a faucet's lever handle a quarter turn clockwise (seen from above).
//
// The same faucet as faucet-open (the scene XML is repeated there): base plate, column and a
// spout pointing away from the robot; the lever (body faucet_link2, hinge knob_Joint_1 at z
// 0.124) is a horizontal bar 0.185 long that starts pointing at the robot (-y) and turns +-90
// degrees. The sites handleStartOpen/Close sit on the bar's two side faces at radius 0.175 on
// its centre line. The expert lowers the hand to obs + (0.04, 0, 0.03), obs = handleStartClose
// - 1 cm: the closed fingers then stand 2.5 cm clear of the bar's +x face with the pads spanning
// the bar's height, and pushing towards -x swings the lever until its tip points -x, at the goal
// base + (-0.175, 0, 0.125).

#include <cmath>

#include "core/status_macros.h"
#include "sim/tasks/task_util.h"

namespace vicx::sim {
namespace {

// The faucet, repeated verbatim in faucet_open.cc so both tasks see the same object.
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

class FaucetClose : public Task {
 public:
  const TaskInfo& info() const override { return info_; }

  SceneParts Parts(const SceneStyle&) const override { return {"", kFaucetXml, ""}; }

  absl::Status Bind(const mjModel* m) override {
    VICX_ASSIGN_OR_RETURN(base_body_, FindId(m, mjOBJ_BODY, "faucetBase"));
    VICX_ASSIGN_OR_RETURN(handle_site_, FindId(m, mjOBJ_SITE, "handleStartClose"));
    VICX_ASSIGN_OR_RETURN(knob_joint_, FindId(m, mjOBJ_JOINT, "knob_Joint_1"));
    return absl::OkStatus();
  }

  void Reset(mjModel* m, mjData* d, Rng& rng) override {
    const Vec3 base = UniformVec(rng, {-0.1, 0.8, 0}, {0.1, 0.85, 0});
    target_ = Add(base, {-0.175, 0, 0.125});
    SetBodyPos(m, base_body_, base);
    SetJointQpos(m, d, knob_joint_, 0);
  }

  bool Success(const SimView& v) const override {
    return Dist(Obs(v), target_) <= 0.07;
  }

  Action Expert(const SimView& v) const override {
    const Vec3 hand = v.hand();
    const Vec3 p = Add(Obs(v), {0.04, 0, 0.03});
    Vec3 to;
    if (DistXY(hand, p) > 0.04) {
      to = Add(p, {0, 0, 0.1});
    } else if (std::abs(hand[2] - p[2]) > 0.04) {
      to = p;
    } else {
      to = Add(p, {-0.1, 0.05, 0});
    }
    return Move(hand, to, 25.0, 1.0);
  }

  std::vector<double> params() const override { return {target_.begin(), target_.end()}; }
  absl::Status set_params(const std::vector<double>& p) override {
    return ParamsToVec(p, &target_);
  }

 private:
  Vec3 Obs(const SimView& v) const { return Add(v.site_pos(handle_site_), {0, 0, -0.01}); }

  TaskInfo info_{"faucet-close", "sawyer_xyz/sawyer_faucet.xml", {0, 0.4, 0.2},
                 {-0.5, 0.40, -0.15}, {0.5, 1.0, 0.5}, false};
  int base_body_ = -1, handle_site_ = -1, knob_joint_ = -1;
  Vec3 target_{-0.175, 0.825, 0.125};
};

}  // namespace

std::unique_ptr<Task> MakeFaucetClose() { return std::make_unique<FaucetClose>(); }

}  // namespace vicx::sim
