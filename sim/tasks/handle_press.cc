// handle-press: push a red lever handle, sticking out of a grey housing, down with the open
// gripper.
//
// Geometry, in the `box` frame: the housing is a grey box (x +-0.06, y +-0.06, z 0..0.2). The
// lever (`handle_link`, a z slide of 0.1 m) is a bar running from inside the housing out to a
// crosswise grip at y -0.216, where site `handleStart` sits on the bar's centre line. The lever
// starts at z 0.12 (bar top 0.13), under the open fingertips at the reset hand pose (hand z 0.2,
// fingertips 4.5 cm lower), so the hand never starts inside it although the grip can lie right
// under the hand. The expert centres the hand 2 cm in front of handleStart, so the rear finger
// (hand y + 0.05) lands on the bar behind the grip and presses it down; success (within 2 cm of
// `goalPress`, z 0.075) holds from 2.5 cm of travel on.
#include <cmath>

#include "core/base/status_macros.h"
#include "sim/tasks/task_util.h"

namespace vicx::sim {
namespace {

constexpr char kHandleXml[] = R"(
<body name="box" pos="0 0.9 0">
  <inertial pos="0 0 0.1" mass="5" diaginertia="0.05 0.05 0.05"/>
  <geom name="housing" class="obj" type="box" pos="0 0 0.1" size="0.06 0.06 0.1" rgba="0.45 0.47 0.5 1"/>
  <geom class="objvis" type="box" pos="0 -0.0612 0.075" size="0.03 0.001 0.065" rgba="0.08 0.08 0.08 1"/>
  <site name="goalPress" pos="0 -0.216 0.075" size="0.01" rgba="0.9 0.2 0.2 1" group="2"/>
  <site name="goalPull" pos="0 -0.216 0.172" size="0.01" rgba="0.2 0.2 0.9 1" group="2"/>
  <body name="handle_link" pos="0 -0.216 0.12">
    <inertial pos="0 0.09 0" mass="0.3" diaginertia="0.001 0.001 0.001"/>
    <joint name="handle_joint" type="slide" axis="0 0 1" range="-0.1 0" damping="30" limited="true"/>
    <geom name="handle_bar" class="obj" type="box" pos="0 0.088 0" size="0.025 0.088 0.01" rgba="0.8 0.12 0.1 1"/>
    <geom name="handle_grip" class="obj" type="capsule" pos="0 0 0" zaxis="1 0 0" size="0.014 0.04" rgba="0.8 0.12 0.1 1"/>
    <site name="handleStart" pos="0 0 0" size="0.01" rgba="1 1 0 1" group="2"/>
  </body>
</body>
)";

class HandlePress : public Task {
 public:
  const TaskInfo& info() const override { return info_; }

  // The bar runs into the housing's slot; the housing is welded to the world, where MuJoCo's
  // parent-child filter does not apply, so the pair is excluded explicitly.
  SceneParts Parts(const SceneStyle&) const override {
    return {"", kHandleXml, R"(<contact><exclude body1="box" body2="handle_link"/></contact>)"};
  }

  absl::Status Bind(const mjModel* m) override {
    VICX_ASSIGN_OR_RETURN(box_body_, FindId(m, mjOBJ_BODY, "box"));
    VICX_ASSIGN_OR_RETURN(const int handle_body, FindId(m, mjOBJ_BODY, "handle_link"));
    // Meta-World leaves the lever's slide unnamed: take the handle body's first joint.
    if (m->body_jntnum[handle_body] < 1) {
      return absl::NotFoundError("body 'handle_link' has no joint");
    }
    handle_joint_ = m->body_jntadr[handle_body];
    VICX_ASSIGN_OR_RETURN(start_site_, FindId(m, mjOBJ_SITE, "handleStart"));
    VICX_ASSIGN_OR_RETURN(press_site_, FindId(m, mjOBJ_SITE, "goalPress"));
    return absl::OkStatus();
  }

  void Reset(mjModel* m, mjData* d, Rng& rng) override {
    const Vec3 box = UniformVec(rng, {-0.1, 0.8, 0.0}, {0.1, 0.9, 0.0});
    SetBodyPos(m, box_body_, box);
    SetJointQpos(m, d, handle_joint_, -0.001);
    // goalPress is fixed on the box; read its world position rather than restating its offset.
    mj_forward(m, d);
    const double* g = d->site_xpos + 3 * press_site_;
    target_ = {g[0], g[1], g[2]};
  }

  bool Success(const SimView& v) const override {
    return std::abs(v.site_pos(start_site_)[2] - target_[2]) <= 0.02;
  }

  Action Expert(const SimView& v) const override {
    const Vec3 hand = v.hand();
    const Vec3 p = Add(v.site_pos(start_site_), {0, -0.02, 0});
    if (DistXY(hand, p) > 0.02) return Move(hand, Add(p, {0, 0, 0.2}), 25.0, -1.0);
    return Move(hand, Add(p, {0, 0, -0.5}), 25.0, -1.0);
  }

  std::vector<double> params() const override { return {target_.begin(), target_.end()}; }
  absl::Status set_params(const std::vector<double>& p) override {
    return ParamsToVec(p, &target_);
  }

 private:
  TaskInfo info_{"handle-press",  "sawyer_xyz/sawyer_handle_press.xml",
                 {0, 0.6, 0.2},   {-0.5, 0.40, 0.05},
                 {0.5, 1.0, 0.5}, false};
  int box_body_ = -1, handle_joint_ = -1, start_site_ = -1, press_site_ = -1;
  Vec3 target_{0, 0.684, 0.075};
};

}  // namespace

std::unique_ptr<Task> MakeHandlePress() { return std::make_unique<HandlePress>(); }

}  // namespace vicx::sim
