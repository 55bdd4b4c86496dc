#include "client/closed_loop.h"

#include "absl/strings/str_cat.h"
#include "core/status_macros.h"

namespace vicx {

absl::StatusOr<ClosedLoopResult> RunClosedLoop(sim::Env& env, OraclePlanner& planner,
                                               const TranslateFn& translate,
                                               const ClosedLoopOptions& o) {
  if (o.budget < 1) return absl::InvalidArgumentError("budget: must be >= 1");
  ClosedLoopResult r;
  for (int c = 1; c <= o.budget; ++c) {
    r.cycles = c;
    VICX_ASSIGN_OR_RETURN(PlanVideo plan, planner.Plan(env.Save(), o.horizon));
    VICX_ASSIGN_OR_RETURN(std::vector<RobotState> states, translate(plan));
    if (states.size() != plan.frames.size()) {
      return absl::InternalError(absl::StrCat("translator returned ", states.size(), " states for ",
                                              plan.frames.size(), " frames"));
    }
    const sim::TrackResult t = sim::TrackStates(env, states, o.tracker);
    r.steps += t.steps;
    if (t.success || env.succeeded()) {
      r.success = true;
      return r;
    }
    if (env.step() >= sim::kMaxEpisodeSteps) return r;
  }
  return r;
}

}  // namespace vicx
