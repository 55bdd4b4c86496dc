// `vicx fit-gripper`: fits a model's gripper head (calib::GripperHead) on recorded episodes.
//
// The head reads the gripper opening from a crop of the arm mask aligned on the fingertips
// below the translated hand. Fitting it needs frames of the model's camera whose opening is
// known and varied at every arm pose: the training dataset plus gripper-sweep calibration
// episodes (the hand sweeping the workspace, fingers opened and closed at random). Each frame's
// crop is centred on its true hand position moved by a random offset of up to `jitter_m` per
// axis, the size of the translator's position error, so that the head learns to read crops
// found from translated positions; the weights are the closed-form ridge regression of the
// recorded opening on the crop. The camera comes from the simulator's camera of the datasets'
// name and frame size. Only the calibration changes (calibration.json and its weights file,
// atomically; its context gate is kept); model.json and the network's weights do not.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/calibration/gripper_head.h"

namespace vicx {

struct FitGripperOptions {
  std::string model_dir;
  std::vector<std::string> datasets;      // fitted on (all of one camera and frame size)
  std::vector<std::string> val_datasets;  // measured on, optional
  int stride = 1;                         // every stride-th frame of each episode
  double jitter_m = 0.01;                 // crop centres: true hand + uniform(-j, j) per axis
  double ridge = 1.0;                     // L2 penalty on the weights (not the bias)
  uint64_t seed = 0;
  bool write = true;  // false: report only
  bool progress = true;
};

// Agreement of the head with the recorded opening on a set of frames.
struct GripperScore {
  std::string datasets;
  int64_t frames = 0;   // read by the head
  int64_t skipped = 0;  // the head found no hand near the (jittered) position
  double mean_abs = 0;  // |head - recorded opening|
  // Frames on which head and recording fall on the same side of the tracker's close_below.
  double decision_agreement = 0;
};

struct GripperFit {
  calib::GripperHead head;
  GripperScore fit;
  std::vector<GripperScore> val;  // one per validation dataset
};

absl::StatusOr<GripperFit> FitGripper(const FitGripperOptions& options);

}  // namespace vicx
