// basketball (training): grasp an orange ball off the table and carry it over a hoop.
//
// Geometry follows the expert's numbers. The ball (radius 3 cm) rests at z 0.03; the expert
// lowers the hand as far as the z bound allows (0.05), so the fingertips (hand - 4.5 cm) end
// just above the table and the pads close across the ball's equator; the ball centre then
// hangs about 3 cm below the hand, close enough for the lift test (ball z + 0.01 within 2.5 cm
// of 0.35) to pass with the hand at 0.35. The success region sits 5 cm above the hoop centre
// (site `goal`), so the ball is carried over the ring rather than dropped through it; the ring
// and net are visual only so that a ball lifted next to the basket cannot catch on them, while
// the backboard and pole collide and stop a ball carried past the hoop inside the success
// region.
//
// A grasp whose fingers closed above the ball (narrower than it while the hand is still over
// it) rests on the ball and can go no further. Meta-World's slower hand meets this when the
// ball lies under the start: the descent begins from rest while the fingers already close.
// The expert then opens them and climbs back until they are open, and tries again from above;
// the last gripper command (open) marks the climb. Grasps that close around the ball never
// meet it, so their rollouts are unchanged.
#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/base/status_macros.h"
#include "sim/tasks/task_util.h"

namespace vicx::sim {
namespace {

constexpr double kHoopRadius = 0.05;
// Finger gaps between the end-effector sites (m): narrower than kShutGap they cannot pass the
// 6 cm ball; at kOpenGap they are nearly fully open (0.1).
constexpr double kShutGap = 0.045, kOpenGap = 0.09;
constexpr Vec3 kGoalOffset{0, -0.083, 0.25};  // hoop centre relative to the basket body

// The hoop as a ring of short capsules around the site `goal` (local frame of basket_goal),
// plus a net tapering from the ring towards a smaller ring below it.
std::string HoopXml() {
  std::string out;
  constexpr int kSegments = 16;
  constexpr double kNetRadius = 0.032, kNetDepth = 0.06;
  for (int i = 0; i < kSegments; ++i) {
    const double a0 = 2 * M_PI * i / kSegments, a1 = 2 * M_PI * (i + 1) / kSegments;
    const double cx = kGoalOffset[0], cy = kGoalOffset[1], cz = kGoalOffset[2];
    absl::StrAppendFormat(
        &out,
        "<geom class=\"objvis\" type=\"capsule\" size=\"0.004\" rgba=\"0.9 0.3 0.05 1\" "
        "fromto=\"%.4f %.4f %.4f %.4f %.4f %.4f\"/>\n",
        cx + kHoopRadius * std::cos(a0), cy + kHoopRadius * std::sin(a0), cz,
        cx + kHoopRadius * std::cos(a1), cy + kHoopRadius * std::sin(a1), cz);
    if (i % 2 == 0) {
      absl::StrAppendFormat(
          &out,
          "<geom class=\"objvis\" type=\"capsule\" size=\"0.0015\" rgba=\"0.95 0.95 0.95 1\" "
          "fromto=\"%.4f %.4f %.4f %.4f %.4f %.4f\"/>\n",
          cx + kHoopRadius * std::cos(a0), cy + kHoopRadius * std::sin(a0), cz,
          cx + kNetRadius * std::cos(a1), cy + kNetRadius * std::sin(a1), cz - kNetDepth);
    }
  }
  return out;
}

class Basketball : public Task {
 public:
  const TaskInfo& info() const override { return info_; }

  SceneParts Parts(const SceneStyle&) const override {
    // The ball is light and as grippy as the pads, so a g = 0.6 squeeze holds it. Its contacts
    // take priority and are stiff: with the default softness the 230 N finger actuators push
    // the pads nearly 2 cm into so light a ball (the grasp closes as far as an empty one); now
    // they sink about 1.5 mm and the opening reads 0.63.
    return {"",
            absl::StrCat(R"(
<body name="bsktball" pos="0 0.6 0.03">
  <freejoint name="bsktball_joint"/>
  <geom name="bsktball_geom" class="obj" type="sphere" size="0.03" mass="0.02" condim="4"
        friction="2 0.05 0.001" priority="1" solref="0.005 1" solimp="0.99 0.995 0.001"
        rgba="0.95 0.45 0.1 1"/>
  <geom class="objvis" type="cylinder" size="0.0302 0.0012" rgba="0.1 0.05 0 1"/>
  <geom class="objvis" type="cylinder" size="0.0302 0.0012" euler="1.5708 0 0"
        rgba="0.1 0.05 0 1"/>
</body>
<body name="basket_goal" pos="0 0.9 0">
  <inertial pos="0 0 0.2" mass="2" diaginertia="0.05 0.05 0.05"/>
  <geom class="obj" type="box" pos="0 0.05 0.01" size="0.06 0.06 0.01" rgba="0.2 0.2 0.25 1"/>
  <geom class="obj" type="cylinder" pos="0 0.03 0.12" size="0.012 0.12" rgba="0.3 0.3 0.35 1"/>
  <geom class="obj" type="box" pos="0 0.017 0.25" size="0.012 0.008 0.03" rgba="0.3 0.3 0.35 1"/>
  <geom name="backboard" class="obj" type="box" pos="0 0 0.31" size="0.11 0.008 0.09"
        rgba="0.95 0.95 0.95 1"/>
  <geom class="objvis" type="box" pos="0 -0.0085 0.285" size="0.04 0.001 0.003"
        rgba="0.85 0.1 0.1 1"/>
  <geom class="objvis" type="box" pos="0 -0.0085 0.33" size="0.04 0.001 0.003"
        rgba="0.85 0.1 0.1 1"/>
  <geom class="objvis" type="box" pos="-0.04 -0.0085 0.3075" size="0.003 0.001 0.0255"
        rgba="0.85 0.1 0.1 1"/>
  <geom class="objvis" type="box" pos="0.04 -0.0085 0.3075" size="0.003 0.001 0.0255"
        rgba="0.85 0.1 0.1 1"/>
  <geom class="objvis" type="box" pos="0 -0.02 0.25" size="0.012 0.012 0.004"
        rgba="0.9 0.3 0.05 1"/>
  )",
                         HoopXml(), R"(
  <site name="goal" pos="0 -0.083 0.25" size="0.01" rgba="0.9 0.2 0.2 0" group="5"/>
</body>
)"),
            ""};
  }

  absl::Status Bind(const mjModel* m) override {
    VICX_ASSIGN_OR_RETURN(ball_body_, FindId(m, mjOBJ_BODY, "bsktball"));
    VICX_ASSIGN_OR_RETURN(basket_body_, FindId(m, mjOBJ_BODY, "basket_goal"));
    VICX_ASSIGN_OR_RETURN(goal_site_, FindId(m, mjOBJ_SITE, "goal"));
    // Meta-World leaves the ball's free joint unnamed: take the body's first joint.
    ball_joint_ = m->body_jntadr[ball_body_];
    if (ball_joint_ < 0 || m->jnt_type[ball_joint_] != mjJNT_FREE) {
      return absl::InvalidArgumentError("body 'bsktball' has no free joint");
    }
    return absl::OkStatus();
  }

  void Reset(mjModel* m, mjData* d, Rng& rng) override {
    Vec3 ball, basket;
    do {
      ball = UniformVec(rng, {-0.1, 0.6, 0.03}, {0.1, 0.7, 0.03});
      basket = UniformVec(rng, {-0.1, 0.85, 0}, {0.1, 0.9, 0});
    } while (DistXY(ball, basket) < 0.15);
    SetBodyPos(m, basket_body_, basket);
    SetFreeJointPos(m, d, ball_joint_, ball);
    // The goal site rides on the basket; read its world position back after moving the basket.
    mj_forward(m, d);
    target_ = SimView{m, d, 0, 0, 0}.site_pos(goal_site_);
  }

  bool Success(const SimView& v) const override {
    const Vec3 e = Sub(v.body_pos(ball_body_), {target_[0], target_[1], 0.3});
    return Norm({e[0], e[1], 2 * e[2]}) <= 0.08;
  }

  Action Expert(const SimView& v) const override {
    const Vec3 hand = v.hand();
    const Vec3 b = Add(v.body_pos(ball_body_), {0, 0, 0.01});
    const Vec3 hoop{target_[0], 0.875, 0.35};
    const double xy = DistXY(hand, b), dz = std::abs(hand[2] - b[2]);
    const double gap = v.finger_gap();
    const bool reopening = v.grip_command() < 0 && gap < kOpenGap;
    if (xy <= 0.04 && hand[2] > b[2] + 0.025 && (gap < kShutGap || reopening)) {
      return Move(hand, Add(b, {0, 0, 0.3}), 25.0, -1.0);
    }
    Vec3 to;
    if (xy > 0.04) {
      to = Add(b, {0, 0, 0.3});
    } else if (dz > 0.025) {
      to = b;
    } else if (std::abs(b[2] - 0.35) > 0.025) {
      to = {hand[0], hand[1], 0.35};
    } else {
      to = hoop;
    }
    const double grip = (xy > 0.04 || dz > 0.15) ? -1.0 : 0.6;
    return Move(hand, to, 25.0, grip);
  }

  std::vector<double> params() const override { return {target_.begin(), target_.end()}; }
  absl::Status set_params(const std::vector<double>& p) override {
    return ParamsToVec(p, &target_);
  }

 private:
  TaskInfo info_{"basketball",    "sawyer_xyz/sawyer_basketball.xml",
                 {0, 0.6, 0.2},   {-0.5, 0.40, 0.05},
                 {0.5, 1.0, 0.5}, true};
  int ball_body_ = -1, ball_joint_ = -1, basket_body_ = -1, goal_site_ = -1;
  Vec3 target_{0, 0.817, 0.25};
};

}  // namespace

std::unique_ptr<Task> MakeBasketball() { return std::make_unique<Basketball>(); }

}  // namespace vicx::sim
