// The video planner interface of the closed loop: (current image, task prompt, frame count) ->
// a plan video, as a video generation model answers it.
//
// Implementations: the embedded oracle (client/loop/oracle_planner.h), any vicx.v1.VideoPlanner
// endpoint (grpc://HOST:PORT, client/rpc/grpc_planner.h) and a JSON-over-HTTP endpoint (http://...,
// client/rpc/http_planner.h). MakePlanner() picks one from a planner spec string.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "core/image/image.h"
#include "sim/embodiment.h"
#include "sim/env.h"

namespace vicx {

struct PlanRequest {
  Image observation;    // full-scene RGB of the current state (what a video model is given)
  std::string prompt;   // the task instruction
  int num_frames = 51;  // frames wanted, the first one the current state (image-to-video)
  // For oracle planners only (a video model ignores them): the simulator state to continue
  // from, the task and embodiment it belongs to, and the run's seed and cycle, which seed the
  // degradation so a plan is reproducible.
  const sim::Snapshot* snapshot = nullptr;
  std::string task;
  std::optional<sim::Embodiment> embodiment;  // none: the planner's scenes' own arm
  uint64_t seed = 0;
  int cycle = 1;
};

struct PlanVideo {
  std::vector<Image> frames;  // frames[0] is the current state
  bool arm_only = true;       // false: full-scene frames that need segmenting
  // Oracle only: per-frame robot masks (1 channel) and the true robot state of every frame.
  std::vector<Image> masks;
  std::vector<RobotState> true_states;
};

class VideoPlanner {
 public:
  virtual ~VideoPlanner() = default;
  virtual absl::StatusOr<PlanVideo> Plan(const PlanRequest& request) = 0;
};

}  // namespace vicx
