#include "client/loop/closed_loop.h"

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace vicx {
namespace {

absl::StatusOr<CycleRecord> Execute(sim::Env& env, int cycle, const PlanVideo& plan,
                                    const TranslateFn& translate,
                                    const sim::TrackerOptions& tracker, RunObserver* observer) {
  VICX_ASSIGN_OR_RETURN(std::vector<RobotState> states, translate(plan));
  if (states.size() != plan.frames.size()) {
    return absl::InternalError(absl::StrCat("translator returned ", states.size(), " states for ",
                                            plan.frames.size(), " frames"));
  }
  sim::StepObserver on_step;
  if (observer) {
    observer->OnPlan(cycle, plan, states);
    on_step = [observer](size_t waypoint) { observer->OnStep(waypoint); };
  }
  const sim::TrackResult t = sim::TrackStates(env, states, tracker, on_step);
  return CycleRecord{int(plan.frames.size()), t.steps, t.success || env.succeeded()};
}

}  // namespace

absl::StatusOr<ClosedLoopResult> RunClosedLoop(sim::Env& env, sim::Renderer& renderer,
                                               VideoPlanner& planner, const TranslateFn& translate,
                                               const ClosedLoopOptions& o) {
  if (o.budget < 1) return absl::InvalidArgumentError("budget: must be >= 1 (0 is open loop)");
  if (o.horizon < 1 || o.horizon > 511) {
    return absl::InvalidArgumentError("horizon: must be within 1..511");
  }
  ClosedLoopResult r;
  for (int c = 1; c <= o.budget; ++c) {
    r.cycles = c;
    const sim::Snapshot snap = env.Save();
    PlanRequest req;
    VICX_RETURN_IF_ERROR(renderer.RenderRgb(env.model(), env.data(), &req.observation));
    req.prompt = o.prompt;
    req.num_frames = o.horizon + 1;
    req.snapshot = &snap;
    req.task = env.options().task;
    req.embodiment = env.options().embodiment;
    req.seed = o.seed;
    req.cycle = c;
    VICX_ASSIGN_OR_RETURN(PlanVideo plan, planner.Plan(req));
    if (plan.frames.size() < 2) {
      return absl::InternalError(absl::StrCat("cycle ", c, ": the planner returned ",
                                              plan.frames.size(), " frames (needs 2 or more)"));
    }
    VICX_ASSIGN_OR_RETURN(CycleRecord rec, Execute(env, c, plan, translate, o.tracker, o.observer));
    r.steps += rec.steps;
    r.per_cycle.push_back(rec);
    if (rec.success) {
      r.success = true;
      return r;
    }
    if (env.step() >= sim::kMaxEpisodeSteps) return r;
  }
  return r;
}

absl::StatusOr<ClosedLoopResult> RunOpenLoop(sim::Env& env, const PlanVideo& plan,
                                             const TranslateFn& translate,
                                             const sim::TrackerOptions& tracker,
                                             RunObserver* observer) {
  if (plan.frames.size() < 2) {
    return absl::InvalidArgumentError("plan video: needs 2 or more frames");
  }
  ClosedLoopResult r;
  VICX_ASSIGN_OR_RETURN(CycleRecord rec, Execute(env, 0, plan, translate, tracker, observer));
  r.steps = rec.steps;
  r.success = rec.success;
  r.per_cycle.push_back(rec);
  return r;
}

}  // namespace vicx
