// The paper's Algorithm 2: plan a video from the current state, translate it into robot
// states, execute them by PID tracking, and replan from where execution left off, until the
// task succeeds or the planning budget C is spent. C = 0 is the open-loop mode: one external
// plan video, translated and executed once.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/rpc/video_planner.h"
#include "sim/env.h"
#include "sim/renderer.h"
#include "sim/state_tracker.h"

namespace vicx {

// A plan video -> one robot state per frame (V2T-ICON, kNN, or the plan's true states).
using TranslateFn = std::function<absl::StatusOr<std::vector<RobotState>>(const PlanVideo&)>;

// Sees a run as it happens (the per-run MP4 of `vicx eval --videos`): each plan with its
// translation, then every env step executing it.
class RunObserver {
 public:
  virtual ~RunObserver() = default;
  virtual void OnPlan(int cycle, const PlanVideo& plan, const std::vector<RobotState>& states) = 0;
  virtual void OnStep(size_t waypoint) = 0;
};

struct ClosedLoopOptions {
  int budget = 10;   // C: planning cycles at most
  int horizon = 50;  // frames per plan after the first
  std::string prompt;
  uint64_t seed = 0;  // the run's seed: with the cycle, it seeds the planner's degradation
  sim::TrackerOptions tracker;
  RunObserver* observer = nullptr;  // not owned; may be null
};

struct CycleRecord {
  int plan_frames = 0;
  int steps = 0;  // env steps executed
  bool success = false;
};

struct ClosedLoopResult {
  bool success = false;
  int cycles = 0;  // planning cycles used (the success cycle, or all of them); 0 for open loop
  int steps = 0;   // env steps executed
  std::vector<CycleRecord> per_cycle;
};

// Runs from the env's current state (the caller resets it to the run's seed). `renderer`
// renders the observation each plan is asked from.
absl::StatusOr<ClosedLoopResult> RunClosedLoop(sim::Env& env, sim::Renderer& renderer,
                                               VideoPlanner& planner, const TranslateFn& translate,
                                               const ClosedLoopOptions& options);

// Open loop (C = 0): translates `plan` (an external video, or one plan asked for beforehand)
// and executes it once.
absl::StatusOr<ClosedLoopResult> RunOpenLoop(sim::Env& env, const PlanVideo& plan,
                                             const TranslateFn& translate,
                                             const sim::TrackerOptions& tracker,
                                             RunObserver* observer = nullptr);

}  // namespace vicx
