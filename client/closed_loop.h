// The paper's Algorithm 2: plan a video from the current state, translate it into robot
// states, execute them by PID tracking, and replan from where execution left off, until the
// task succeeds or the planning budget C is spent.
#pragma once

#include <functional>
#include <vector>

#include "absl/status/statusor.h"
#include "client/oracle_planner.h"
#include "sim/env.h"
#include "sim/state_tracker.h"

namespace vicx {

// A plan video -> one robot state per frame (V2T-ICON, kNN, or the plan's true states).
using TranslateFn = std::function<absl::StatusOr<std::vector<RobotState>>(const PlanVideo&)>;

struct ClosedLoopOptions {
  int budget = 10;   // C: planning cycles at most
  int horizon = 50;  // frames per plan after the first
  sim::TrackerOptions tracker;
};

struct ClosedLoopResult {
  bool success = false;
  int cycles = 0;  // planning cycles used (the success cycle, or all of them)
  int steps = 0;   // env steps executed
};

// Runs from the env's current state (the caller resets it to the run's seed).
absl::StatusOr<ClosedLoopResult> RunClosedLoop(sim::Env& env, OraclePlanner& planner,
                                               const TranslateFn& translate,
                                               const ClosedLoopOptions& options);

}  // namespace vicx
