// Open loop on an external plan video (`vicx execute`): the scene of `task` reset with `seed`
// (the video's first frame shows it), the video translated by a vicx-server and the states
// executed once by PID tracking.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/loop/closed_loop.h"
#include "client/loop/plan_translators.h"
#include "client/rpc/translator_client.h"
#include "sim/embodiment.h"

namespace vicx {

struct ExternalPlan {
  std::string task;
  uint64_t seed = 0;
  sim::Embodiment embodiment = sim::Embodiment::kCanonical;
  TranslatorKind translator = TranslatorKind::kV2t5;  // not kTrue: no true states come with it
  std::vector<Image> frames;
  bool full_scene = false;  // segmented by a colour key on the embodiment's robot colours
  std::string scene_dir;    // Meta-World's scene files (sim::EnvOptions::scene_dir)
};

absl::StatusOr<ClosedLoopResult> ExecuteExternalPlan(ExternalPlan plan, TranslatorClient& client);

}  // namespace vicx
