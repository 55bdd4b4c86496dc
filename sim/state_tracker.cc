#include "sim/state_tracker.h"

#include <algorithm>
#include <cmath>

namespace vicx::sim {

TrackResult TrackStates(Env& env, const std::vector<RobotState>& plan, const TrackerOptions& o,
                        const StepObserver& on_step) {
  TrackResult r;
  if (plan.size() < 2) return r;
  // Where the last waypoint's target is pushed to (the last waypoint itself without a push).
  const RobotState& end = plan.back();
  RobotState pushed = end;
  if (o.final_push_m > 0) {
    const RobotState& from =
        plan[plan.size() - 1 - std::min(plan.size() - 1, size_t(kPushWaypoints))];
    Vec3 dir{double(end[0]) - from[0], double(end[1]) - from[1], double(end[2]) - from[2]};
    const double travel = Norm(dir);
    if (travel >= kPushMinTravel) {
      for (int d = 0; d < 3; ++d)
        pushed[size_t(d)] = float(end[d] + dir[d] / travel * o.final_push_m);
    }
  }
  Vec3 integral{0, 0, 0}, prev{0, 0, 0};
  bool have_prev = false;
  double err_sum = 0;
  for (size_t i = 1; i < plan.size(); ++i) {
    const bool last = i + 1 == plan.size();
    const RobotState& target = last ? pushed : plan[i];
    const size_t ahead = std::min(plan.size() - 1, i + size_t(std::max(o.gripper_lookahead, 0)));
    const double grip = plan[ahead][3] < o.close_below ? 1.0 : -1.0;
    double dist = 0;
    const int budget =
        std::max(o.steps_per_waypoint, 1) + (last ? std::max(o.final_hold_steps, 0) : 0);
    for (int k = 0; k < budget; ++k) {
      const Vec3 hand = env.Hand();
      Vec3 e;  // cm
      for (int d = 0; d < 3; ++d) e[d] = (double(target[d]) - hand[d]) * 100.0;
      dist = Norm(e) / 100.0;
      if (k > 0 && dist <= o.tolerance_m && !last) break;
      Action a;
      for (int d = 0; d < 3; ++d) {
        integral[d] += e[d];
        const double de = have_prev ? e[d] - prev[d] : 0.0;
        const double ff =
            k == 0 ? o.kv * (double(target[d]) - double(plan[i - 1][d])) * 100.0 : 0.0;
        a[size_t(d)] = std::clamp(o.kp * e[d] + o.ki * integral[d] + o.kd * de + ff, -1.0, 1.0);
      }
      prev = e;
      have_prev = true;
      a[3] = grip;
      const StepResult s = env.Step(a);
      ++r.steps;
      if (on_step) on_step(i);
      if (s.success || env.succeeded()) {
        r.success = true;
        r.waypoints = int(i);
        r.mean_error_m = (err_sum + dist) / double(i);
        return r;
      }
      if (s.truncated) {
        r.waypoints = int(i);
        r.mean_error_m = (err_sum + dist) / double(i);
        return r;
      }
    }
    err_sum += dist;
    r.waypoints = int(i);
  }
  r.mean_error_m = err_sum / double(r.waypoints);
  return r;
}

std::vector<RobotState> RecordExpertStates(Env& env) {
  std::vector<RobotState> plan{env.State()};
  while (true) {
    const StepResult r = env.Step(env.ExpertAction());
    plan.push_back(env.State());
    if (r.success || r.truncated) return plan;
  }
}

}  // namespace vicx::sim
