// Rolls out a task's scripted expert and records rendered frames and robot states.
//
// One rollout is frame 0 = the state after reset, then one frame after every env step, until
// the task succeeds or the 500-step cap; so an episode of S steps has S + 1 frames.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include "absl/status/status.h"
#include "core/data/dataset.h"
#include "core/image/camera.h"
#include "sim/env.h"
#include "sim/renderer.h"

namespace vicx {

struct RolloutResult {
  int frames = 0;
  bool success = false;
  int success_step = -1;
};

// A task's environment with a renderer for it, as the tools create them.
struct RenderedSimOptions {
  std::string task;
  sim::Embodiment embodiment = sim::Embodiment::kCanonical;
  std::string scene_dir;
  sim::RenderOptions render;
};
struct RenderedSim {
  std::unique_ptr<sim::Env> env;
  std::unique_ptr<sim::Renderer> renderer;
};
absl::StatusOr<RenderedSim> MakeRenderedSim(const RenderedSimOptions& options);

// The camera matrix of a dataset's frames, from its manifest's camera and frame size (the
// cameras are the same in every scene).
absl::StatusOr<CameraMatrix> DatasetCamera(const DatasetManifest& manifest);

// One RenderedSim per (task, embodiment), made on first use with the shared scene and render
// options: what a worker that runs many tasks keeps.
class RenderedSimCache {
 public:
  RenderedSimCache(std::string scene_dir, sim::RenderOptions render)
      : scene_dir_(std::move(scene_dir)), render_(render) {}
  absl::StatusOr<RenderedSim*> Get(const std::string& task, sim::Embodiment embodiment);

 private:
  std::string scene_dir_;
  sim::RenderOptions render_;
  std::map<std::pair<std::string, sim::Embodiment>, RenderedSim> sims_;
};

// Calls `on_frame(frame, state)` for every recorded frame; stops at the first error.
using FrameSink = std::function<absl::Status(const sim::Frame&, const RobotState&)>;

absl::StatusOr<RolloutResult> RunExpertRollout(sim::Env& env, sim::Renderer& renderer,
                                               uint64_t seed, const FrameSink& on_frame);

}  // namespace vicx
