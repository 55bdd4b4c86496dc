#include "client/loop/oracle_planner.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace vicx {

absl::StatusOr<std::unique_ptr<OraclePlanner>> OraclePlanner::Create(const OracleOptions& o) {
  VICX_RETURN_IF_ERROR(ValidateProfile(o.profile));
  return std::unique_ptr<OraclePlanner>(new OraclePlanner(o));
}

absl::StatusOr<PlanVideo> OraclePlanner::Plan(const PlanRequest& req) {
  if (req.num_frames < 2 || req.num_frames > 512) {
    return absl::InvalidArgumentError(
        absl::StrCat("num_frames: ", req.num_frames, " is outside 2..512"));
  }
  if (req.snapshot == nullptr) {
    return absl::InvalidArgumentError("oracle planner: the request carries no simulator snapshot");
  }
  if (req.cycle < 1) return absl::InvalidArgumentError("cycle: must be >= 1");
  const sim::Embodiment embodiment =
      req.embodiment.value_or(sim::DefaultEmbodiment(!o_.scene_dir.empty()));
  VICX_ASSIGN_OR_RETURN(RenderedSim * sim, sims_.Get(req.task, embodiment));
  // The next plan may come on another thread (vicx-videogen's request threads).
  struct Unbind {
    sim::Renderer* r;
    ~Unbind() { r->ReleaseContext(); }
  } unbind{sim->renderer.get()};
  sim::Env& env = *sim->env;
  Rng rng(SeedFor(req.seed * 1000003ull + uint64_t(req.cycle), "oracle-plan"));
  const CycleDegradation cyc = DrawCycle(o_.profile, rng);
  const int last_frame = req.num_frames - 1;
  const int max_steps = int(std::lround(last_frame * cyc.speed));

  // 1. The expert's actions from the snapshot, until success or the episode cap.
  VICX_RETURN_IF_ERROR(env.Restore(*req.snapshot));
  std::vector<sim::Action> actions;
  for (int k = 0; k < max_steps; ++k) {
    const sim::Action a = env.ExpertAction();
    actions.push_back(a);
    const sim::StepResult r = env.Step(a);
    if (r.truncated || r.success) break;
  }

  // 2. Replay, displaced by the plan error, rendering the frames the playback speed picks.
  VICX_RETURN_IF_ERROR(env.Restore(*req.snapshot));
  auto offset = [&](int k) {
    const double f = std::min(1.0, double(k) / o_.profile.target_error_ramp_steps);
    return std::array<double, 2>{cyc.offset_x * f, cyc.offset_y * f};
  };
  PlanVideo plan;
  plan.arm_only = !o_.full_scene;
  sim::Frame frame;
  auto record = [&]() -> absl::Status {
    VICX_RETURN_IF_ERROR(sim->renderer->Render(env.model(), env.data(), &frame));
    plan.frames.push_back(o_.full_scene ? std::move(frame.rgb) : std::move(frame.arm_only));
    plan.masks.push_back(std::move(frame.mask));
    plan.true_states.push_back(env.State());
    return absl::OkStatus();
  };
  int total = int(actions.size()), k = 0;  // steps available, steps replayed
  VICX_RETURN_IF_ERROR(record());
  for (int i = 1; i <= last_frame; ++i) {
    const int want = std::min(int(std::lround(i * cyc.speed)), total);
    if (want == k && k == total) break;  // the plan ended with the previous frame
    while (k < want) {
      sim::Action a = actions[size_t(k)];
      if (cyc.target_error) {
        const auto d0 = offset(k), d1 = offset(k + 1);
        a[0] = std::clamp(a[0] + 100.0 * (d1[0] - d0[0]), -1.0, 1.0);
        a[1] = std::clamp(a[1] + 100.0 * (d1[1] - d0[1]), -1.0, 1.0);
      }
      const sim::StepResult r = env.Step(a);
      ++k;
      if (r.truncated || r.success) total = k;  // a displaced plan may end sooner
      if (k == total) break;
    }
    VICX_RETURN_IF_ERROR(record());
  }
  // 3. Image degradation, per frame.
  for (size_t i = 0; i < plan.frames.size(); ++i) {
    DegradeFrame(o_.profile, cyc, rng, &plan.frames[i], &plan.masks[i]);
  }
  // Arm-only frames keep their masks too: what a segmenter hands over with the frames it cut
  // out, and what a model whose encoder reads masks reads (its store was built from masks).
  return plan;
}

}  // namespace vicx
