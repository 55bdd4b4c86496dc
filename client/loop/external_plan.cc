#include "client/loop/external_plan.h"

#include <utility>

#include "core/base/flags.h"
#include "core/base/status_macros.h"
#include "sim/env.h"

namespace vicx {

absl::StatusOr<ClosedLoopResult> ExecuteExternalPlan(ExternalPlan plan, TranslatorClient& client) {
  if (plan.translator == TranslatorKind::kTrue) {
    return absl::InvalidArgumentError("--translator: an external video has no true states");
  }
  sim::EnvOptions eo;
  eo.task = plan.task;
  eo.embodiment = plan.embodiment;
  eo.scene_dir = plan.scene_dir;
  auto env = sim::Env::Create(eo);
  if (!env.ok()) return UnderFlag(env.status(), "--task");
  PlanVideo video;
  video.frames = std::move(plan.frames);
  video.arm_only = !plan.full_scene;
  (*env)->Reset(plan.seed);
  const TranslateFn fn = MakeTranslateFn(plan.translator, TranslationBackend{nullptr, &client},
                                         SegmentMethod::kColorKey, plan.embodiment);
  return RunOpenLoop(**env, video, fn, sim::TrackerOptions());
}

}  // namespace vicx
