// `vicx eval-segmentation`: how well each segmentation method finds the robot in full-scene
// frames, per task and arm, and what it costs.
//
// Fresh expert rollouts (held-out seeds) are rendered here, so that every frame comes with the
// simulator's exact robot mask and the clean plate background difference needs: the scene at
// reset with the robot's geoms left out. Each kept frame gets the degradations of a plan
// profile (generative by default: the robot's colour and brightness, blur, noise, a small
// shift, the mask shifted with it), drawn from a seed of its own. Then the learned segmenter,
// a colour key on the arm's own colours, and background difference against the clean plate
// segment the same frame; the report gives the mean mask IoU (robot pixels) of each, per task,
// and the median time per frame of each on this thread.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "sim/renderer.h"

namespace vicx {

struct EvalSegmentationOptions {
  std::string segmenter_dir;
  std::vector<std::string> tasks;        // empty: every task scene of ours (or Meta-World's)
  std::vector<std::string> embodiments;  // empty: canonical and industrial
  uint64_t seed_start = 100000;
  int seeds = 1;         // rollouts per task and arm
  int frame_stride = 5;  // every n-th frame of a rollout is segmented
  std::string profile = "generative";
  int background_threshold = 30;
  std::string scene_dir;  // Meta-World's scene files; empty: ours
  sim::RenderOptions render;
  std::string report_json;  // written atomically when non-empty
  // When set, the first kept frame of each (arm, task) is written there as it was segmented:
  // ARM_TASK_frame.png, _truth.png and one _METHOD.png mask per method.
  std::string examples_dir;
  bool progress = true;
};

// Runs the evaluation; returns the report as Markdown tables.
absl::StatusOr<std::string> RunEvalSegmentation(const EvalSegmentationOptions& options);

}  // namespace vicx
