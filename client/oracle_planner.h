// The oracle video planner: a stand-in for a video generation model that knows the physics.
//
// Given the client's simulator snapshot, it restores its own copy of the scene, runs the task's
// scripted expert for the plan horizon and renders each step, so a "generated video" is the
// arm-only frames of what the expert would do from here, with the true robot state of every
// frame alongside (for true-state replay, the translators' upper bound). Degradation profiles
// (plan errors, resampling, blur, noise) that make plans hard the way generated videos are
// hard are not implemented yet (issue 6).
#pragma once

#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "client/expert_rollout.h"
#include "core/dataset.h"
#include "core/image.h"
#include "sim/env.h"

namespace vicx {

struct PlanVideo {
  std::vector<Image> frames;            // arm-only; frames[0] is the snapshot's own state
  std::vector<RobotState> true_states;  // one per frame
};

class OraclePlanner {
 public:
  // Its own env and renderer for `options`' task and embodiment.
  static absl::StatusOr<std::unique_ptr<OraclePlanner>> Create(const RenderedSimOptions& options);

  // Frames 0..horizon (fewer if the expert succeeds or the episode cap comes first).
  absl::StatusOr<PlanVideo> Plan(const sim::Snapshot& from, int horizon);

 private:
  OraclePlanner() = default;
  RenderedSim sim_;
};

}  // namespace vicx
