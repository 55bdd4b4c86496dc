// The oracle video planner: a stand-in for a video generation model that knows the physics.
//
// Given the client's simulator snapshot, it restores its own copy of the scene, runs the task's
// scripted expert for the plan horizon and renders it, so a "generated video" is what the
// expert would do from here, with the true robot state of every frame alongside (for
// true-state replay, the translators' upper bound). A degradation profile
// (client/loop/plan_degradation.h) makes the plan wrong or hard the way generated videos are:
//   1. the expert runs from the snapshot and its actions are recorded (no rendering);
//   2. the actions are replayed from the snapshot, displaced by the cycle's plan error if it
//      has one, and the frames are rendered at the cycle's playback speed: frame i shows env
//      step round(i * speed);
//   3. every frame gets the cycle's blur, colour shift, noise and jitter.
// The true states are those of the replay, i.e. of what the (possibly wrong) video shows.
#pragma once

#include <memory>
#include <utility>

#include "absl/status/statusor.h"
#include "client/loop/plan_degradation.h"
#include "client/rpc/video_planner.h"
#include "sim/expert_rollout.h"

namespace vicx {

struct OracleOptions {
  DegradationProfile profile;  // default: clean
  bool full_scene = false;     // hand over full-scene frames (with masks) instead of arm-only
  sim::RenderOptions render;
  std::string scene_dir;
};

class OraclePlanner : public VideoPlanner {
 public:
  static absl::StatusOr<std::unique_ptr<OraclePlanner>> Create(const OracleOptions& options);

  // Needs request.snapshot and task (no embodiment: the scenes' own arm); the observation and
  // prompt are not read.
  absl::StatusOr<PlanVideo> Plan(const PlanRequest& request) override;

 private:
  explicit OraclePlanner(OracleOptions o) : o_(std::move(o)), sims_(o_.scene_dir, o_.render) {}

  OracleOptions o_;
  RenderedSimCache sims_;
};

}  // namespace vicx
