// sweep-soccer-into-hole (our own stress scene, not in Meta-World): the closed gripper sweeps a
// soccer ball across a grass board into a hole in it.
//
// The shared table top cannot be cut, so the "pitch" is a 5 cm thick green board lying on it,
// built from four boxes around a 10 cm square opening; the table under the opening is the pit's
// floor and the opening is lined with black. The board moves with the hole (its body frame is
// the hole centre) and is large enough to carry the ball and the pushing hand for every draw.
// The ball (radius 3 cm) rests on the board at z 0.08; in the pit its centre sits 2 cm below the
// rim, and success asks for the centre below the rim inside the opening, which only a ball that
// has dropped in satisfies. The ball sets its own contact parameters (priority): friction 0.5,
// so that the fingers' friction-2 pads cannot wedge it against the board (with both at 1 or more
// the pad pins the ball down and drags it), and rolling friction, so it stops within a few cm.
// The expert holds the hand at z 0.11, so the fingers (hand z -+0.045) clear the board by
// 1.5 cm and cover the ball's equator, comes down behind the ball on the ball-hole line and
// pushes along that line, re-aiming every step. The fingers' flat face pushes mostly along its
// normal (+y), so on a slanted line the ball drifts across it; past 2.5 cm the hand lifts and
// comes down behind the ball again on the new line.
#include <algorithm>
#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/base/status_macros.h"
#include "sim/tasks/task_util.h"

namespace vicx::sim {
namespace {

constexpr double kBallRadius = 0.03;
constexpr double kHoleHalf = 0.05;  // half-width of the square opening
constexpr double kRimZ = 0.05;      // board top
constexpr double kPushZ = 0.11;     // hand height while sweeping
constexpr double kHighZ = 0.20;     // hand height while repositioning (fingers over the ball)

// Black pentagon patches at the icosahedron's vertices, as flat ellipsoids on the surface.
std::string BallPatches() {
  const double phi = (1 + std::sqrt(5.0)) / 2, n = std::sqrt(1 + phi * phi);
  const double a = 1 / n, b = phi / n;
  const double v[12][3] = {{0, a, b}, {0, a, -b}, {0, -a, b}, {0, -a, -b},
                           {a, b, 0}, {a, -b, 0}, {-a, b, 0}, {-a, -b, 0},
                           {b, 0, a}, {b, 0, -a}, {-b, 0, a}, {-b, 0, -a}};
  std::string out;
  const double d = kBallRadius - 0.0015;
  for (const auto& p : v) {
    absl::StrAppendFormat(
        &out,
        R"(<geom class="objvis" type="ellipsoid" pos="%.4f %.4f %.4f" zaxis="%.4f %.4f %.4f" size="0.0115 0.0115 0.003" rgba="0.05 0.05 0.05 1"/>)"
        "\n",
        d * p[0], d * p[1], d * p[2], p[0], p[1], p[2]);
  }
  return out;
}

std::string SceneXml() {
  const double w = kHoleHalf, h = kRimZ / 2;
  std::string out = absl::StrFormat(
      R"(
<body name="pitch" pos="0 0.83 0">
  <inertial pos="0 0 0.025" mass="5" diaginertia="0.1 0.1 0.1"/>
  <geom name="pitch_back" class="obj" type="box" pos="0 %.4f %.4f" size="0.3 0.035 %.4f" rgba="0.2 0.52 0.22 1"/>
  <geom name="pitch_front" class="obj" type="box" pos="0 %.4f %.4f" size="0.3 0.175 %.4f" rgba="0.2 0.52 0.22 1"/>
  <geom name="pitch_left" class="obj" type="box" pos="%.4f 0 %.4f" size="0.125 %.4f %.4f" rgba="0.2 0.52 0.22 1"/>
  <geom name="pitch_right" class="obj" type="box" pos="%.4f 0 %.4f" size="0.125 %.4f %.4f" rgba="0.2 0.52 0.22 1"/>
  <geom class="objvis" type="box" pos="0 0 0.0008" size="%.4f %.4f 0.0008" rgba="0.03 0.03 0.03 1"/>
  <geom class="objvis" type="box" pos="0 %.4f %.4f" size="%.4f 0.0008 %.4f" rgba="0.05 0.05 0.05 1"/>
  <geom class="objvis" type="box" pos="0 %.4f %.4f" size="%.4f 0.0008 %.4f" rgba="0.05 0.05 0.05 1"/>
  <geom class="objvis" type="box" pos="%.4f 0 %.4f" size="0.0008 %.4f %.4f" rgba="0.05 0.05 0.05 1"/>
  <geom class="objvis" type="box" pos="%.4f 0 %.4f" size="0.0008 %.4f %.4f" rgba="0.05 0.05 0.05 1"/>
  <geom class="objvis" type="box" pos="0 %.4f %.4f" size="%.4f 0.004 0.0006" rgba="0.95 0.95 0.95 1"/>
  <geom class="objvis" type="box" pos="0 %.4f %.4f" size="%.4f 0.004 0.0006" rgba="0.95 0.95 0.95 1"/>
  <geom class="objvis" type="box" pos="%.4f 0 %.4f" size="0.004 %.4f 0.0006" rgba="0.95 0.95 0.95 1"/>
  <geom class="objvis" type="box" pos="%.4f 0 %.4f" size="0.004 %.4f 0.0006" rgba="0.95 0.95 0.95 1"/>
  <site name="goal" pos="0 0 %.4f" size="0.01" rgba="0.9 0.2 0.2 1" group="2"/>
</body>
<body name="soccer_ball" pos="0 0.62 %.4f">
  <freejoint name="soccer_ball_joint"/>
  <geom name="soccer_ball_geom" class="obj" type="sphere" size="%.4f" mass="0.15" condim="6" priority="1" friction="0.5 0.005 0.004" rgba="0.97 0.97 0.97 1"/>
)",
      // Board: back, front, left, right of the opening.
      w + 0.035, h, h, -(w + 0.175), h, h, -(w + 0.125), h, w, h, w + 0.125, h, w, h,
      // Black lining: floor, then the four walls.
      w, w, w - 0.0008, h, w, h, -(w - 0.0008), h, w, h, -(w - 0.0008), h, w, h, w - 0.0008, h, w,
      h,
      // White rim line on the board top.
      w + 0.004, kRimZ + 0.0006, w + 0.008, -(w + 0.004), kRimZ + 0.0006, w + 0.008, -(w + 0.004),
      kRimZ + 0.0006, w, w + 0.004, kRimZ + 0.0006, w,
      // Goal site, ball.
      kRimZ, kRimZ + kBallRadius, kBallRadius);
  absl::StrAppend(&out, BallPatches(), "</body>\n");
  return out;
}

class SweepSoccerIntoHole : public Task {
 public:
  const TaskInfo& info() const override { return info_; }

  SceneParts Parts(const SceneStyle&) const override { return {"", SceneXml(), ""}; }

  absl::Status Bind(const mjModel* m) override {
    VICX_ASSIGN_OR_RETURN(pitch_body_, FindId(m, mjOBJ_BODY, "pitch"));
    VICX_ASSIGN_OR_RETURN(ball_body_, FindId(m, mjOBJ_BODY, "soccer_ball"));
    VICX_ASSIGN_OR_RETURN(ball_joint_, FindId(m, mjOBJ_JOINT, "soccer_ball_joint"));
    return absl::OkStatus();
  }

  void Reset(mjModel* m, mjData* d, Rng& rng) override {
    Vec3 ball, hole;
    do {
      ball = UniformVec(rng, {-0.12, 0.58, kRimZ + kBallRadius}, {0.12, 0.66, kRimZ + kBallRadius});
      hole = UniformVec(rng, {-0.12, 0.80, 0.0}, {0.12, 0.86, 0.0});
    } while (DistXY(ball, hole) < 0.16);
    hole_ = hole;
    SetBodyPos(m, pitch_body_, hole_);
    SetFreeJointPos(m, d, ball_joint_, ball);
  }

  bool Success(const SimView& v) const override {
    const Vec3 b = v.body_pos(ball_body_);
    return b[2] < kRimZ && std::abs(b[0] - hole_[0]) < kHoleHalf &&
           std::abs(b[1] - hole_[1]) < kHoleHalf;
  }

  Action Expert(const SimView& v) const override {
    constexpr double kGrip = 1.0, kGain = 10.0, kMoveGain = 25.0;
    const Vec3 hand = v.hand(), ball = v.body_pos(ball_body_);
    const double dx = hole_[0] - ball[0], dy = hole_[1] - ball[1];
    const double len = std::max(std::hypot(dx, dy), 1e-6);
    const double ux = dx / len, uy = dy / len;  // ball -> hole
    // Hand relative to the ball along the line (s < 0: behind) and across it.
    const double rx = hand[0] - ball[0], ry = hand[1] - ball[1];
    const double s = rx * ux + ry * uy, l = -rx * uy + ry * ux;
    if (hand[2] < kPushZ + 0.03) {
      if (s < -0.03 && std::abs(l) < 0.025) {
        // Aim 1 cm short of the ball's centre: about 4 cm past the contact, a steady push.
        return Move(hand, {ball[0] - 0.01 * ux, ball[1] - 0.01 * uy, kPushZ}, kGain, kGrip);
      }
      return Move(hand, {hand[0], hand[1], kHighZ}, kMoveGain, kGrip);  // out of line: lift clear
    }
    const Vec3 behind{ball[0] - 0.07 * ux, ball[1] - 0.07 * uy, kHighZ};
    if (DistXY(hand, behind) > 0.015) return Move(hand, behind, kMoveGain, kGrip);
    return Move(hand, {behind[0], behind[1], kPushZ}, kMoveGain, kGrip);
  }

  std::vector<double> params() const override { return {hole_.begin(), hole_.end()}; }
  absl::Status set_params(const std::vector<double>& p) override { return ParamsToVec(p, &hole_); }

 private:
  TaskInfo info_{"sweep-soccer-into-hole", "",   {0, 0.6, 0.2}, {-0.5, 0.40, 0.05},
                 {0.5, 1.0, 0.5},          false};
  int pitch_body_ = -1, ball_body_ = -1, ball_joint_ = -1;
  Vec3 hole_{0, 0.83, 0};
};

}  // namespace

std::unique_ptr<Task> MakeSweepSoccerIntoHole() { return std::make_unique<SweepSoccerIntoHole>(); }

}  // namespace vicx::sim
