#include "client/oracle_planner.h"

#include "absl/strings/str_cat.h"
#include "core/status_macros.h"

namespace vicx {

absl::StatusOr<std::unique_ptr<OraclePlanner>> OraclePlanner::Create(
    const RenderedSimOptions& options) {
  std::unique_ptr<OraclePlanner> p(new OraclePlanner());
  VICX_ASSIGN_OR_RETURN(p->sim_, MakeRenderedSim(options));
  return p;
}

absl::StatusOr<PlanVideo> OraclePlanner::Plan(const sim::Snapshot& from, int horizon) {
  if (horizon < 1) return absl::InvalidArgumentError("horizon: must be >= 1");
  sim::Env& env = *sim_.env;
  VICX_RETURN_IF_ERROR(env.Restore(from));
  PlanVideo plan;
  sim::Frame frame;
  for (int i = 0;; ++i) {
    VICX_RETURN_IF_ERROR(sim_.renderer->Render(env.model(), env.data(), &frame));
    plan.frames.push_back(std::move(frame.arm_only));
    plan.true_states.push_back(env.State());
    if (i == horizon) break;
    const sim::StepResult r = env.Step(env.ExpertAction());
    if (r.truncated || (r.success && i > 0)) {
      // One more frame shows the state the step reached.
      VICX_RETURN_IF_ERROR(sim_.renderer->Render(env.model(), env.data(), &frame));
      plan.frames.push_back(std::move(frame.arm_only));
      plan.true_states.push_back(env.State());
      break;
    }
  }
  return plan;
}

}  // namespace vicx
