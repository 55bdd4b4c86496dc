#include "client/loop/external_plan.h"

#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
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
  if (!env.ok()) {
    if (absl::StartsWith(env.status().message(), "--")) return env.status();  // names its flag
    return absl::InvalidArgumentError(absl::StrCat("--task: ", env.status().message()));
  }
  PlanVideo video;
  video.frames = std::move(plan.frames);
  video.arm_only = !plan.full_scene;
  (*env)->Reset(plan.seed);
  const TranslateFn fn = MakeTranslateFn(plan.translator, TranslationBackend{nullptr, &client},
                                         SegmentMethod::kColorKey, plan.embodiment);
  return RunOpenLoop(**env, video, fn, sim::TrackerOptions());
}

}  // namespace vicx
