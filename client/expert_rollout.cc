#include "client/expert_rollout.h"

#include "core/status_macros.h"

namespace vicx {

absl::StatusOr<RolloutResult> RunExpertRollout(sim::Env& env, sim::Renderer& renderer,
                                               uint64_t seed, const FrameSink& on_frame) {
  env.Reset(seed);
  RolloutResult out;
  sim::Frame frame;
  while (true) {
    VICX_RETURN_IF_ERROR(renderer.Render(env.model(), env.data(), &frame));
    VICX_RETURN_IF_ERROR(on_frame(frame, env.State()));
    ++out.frames;
    if (env.succeeded() || env.step() >= sim::kMaxEpisodeSteps) break;
    env.Step(env.ExpertAction());
  }
  out.success = env.succeeded();
  out.success_step = env.success_step();
  return out;
}

}  // namespace vicx
