// Executes a planned robot-state trajectory in the simulator by PID tracking: the executor of
// the paper's Algorithm 2, which turns translated states (hand xyz + gripper opening) into
// Meta-World actions.
//
// Position: for each waypoint in turn, actions a = clip(kp * e + ki * sum(e) + kd * de) on the
// hand's position error e (in cm, so kp = 1 moves the mocap target by the whole error, up to
// the 1 cm a step that the action limit allows) plus a feed-forward of the plan's velocity, for
// at most `steps_per_waypoint` env steps (the last waypoint: `final_hold_steps` more, its target
// pushed `final_push_m` on along the plan's last motion) or until the hand is within
// `tolerance_m`. Gripper: the plan's opening `gripper_lookahead` waypoints ahead decides: close
// (+1) below `close_below`, open (-1) otherwise. Looking ahead compensates for the fingers'
// travel time, which the opening in a video only shows after the command was given. Tracking
// stops at the task's success or at the episode's step cap.
#pragma once

#include <functional>
#include <vector>

#include "core/data/dataset.h"
#include "sim/env.h"

namespace vicx::sim {

// Defaults tuned on true-state replay (tests/bench/replay_bench.cc), seeds 0..19 of our scenes
// and, for the final hold and push, of Meta-World's (docs/metaworld-benchmark.md).
struct TrackerOptions {
  double kp = 2.0;
  double ki = 0.0;
  double kd = 0.0;
  // Feed-forward of the plan's own velocity (cm per waypoint), on the first step at a waypoint:
  // keeps pushes and throws at the plan's speed instead of stopping at every waypoint.
  double kv = 0.5;
  int steps_per_waypoint = 3;
  double tolerance_m = 0.004;
  int gripper_lookahead = 5;
  // Extra steps spent on the last waypoint: a plan that ends just short of success (the task
  // criterion needs the hand to settle) gets the chance to get there.
  int final_hold_steps = 20;
  // At the last waypoint the target runs this far past it, along the plan's motion over its
  // last kPushWaypoints waypoints (when that moved at least kPushMinTravel): a plan that ends in
  // a push (a button, a door) ends where the pushed thing stopped, and only pushing on gives
  // the force that finishes it. 0: the last waypoint itself.
  double final_push_m = 0.02;
  double close_below = 0.8;  // plan opening (0 closed .. 1 open) under which the gripper closes
};

inline constexpr int kPushWaypoints = 5;
inline constexpr double kPushMinTravel = 0.005;  // m

struct TrackResult {
  bool success = false;
  int steps = 0;            // env steps taken by this call
  int waypoints = 0;        // waypoints visited
  double mean_error_m = 0;  // hand-to-waypoint distance when leaving each waypoint
};

// Called after every env step with the index of the waypoint being tracked (for recording).
using StepObserver = std::function<void(size_t waypoint)>;

// Tracks plan[1..] from the env's current state (plan[0] is where the plan starts, normally the
// current state). Returns at success, at the step cap, or after the last waypoint.
TrackResult TrackStates(Env& env, const std::vector<RobotState>& plan, const TrackerOptions& o,
                        const StepObserver& on_step = nullptr);

// The scripted expert's rollout from the env's current state as robot states, one per env step
// as plan videos have one frame per step (the first is the current state), until success or the
// step cap. The env is left where the expert ended; Save() before and Restore() to replay.
std::vector<RobotState> RecordExpertStates(Env& env);

}  // namespace vicx::sim
