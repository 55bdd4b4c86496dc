// `vicx calibrate-segmenter`: the learned segmenter's logit threshold, chosen on validation
// videos by what it costs in translation.
//
// Where the cut falls matters downstream more than its IoU says: a silhouette encoder counts
// every non-black pixel the cut keeps, so a halo of background at the edges moves the features
// more than a dark part left out, and the gripper head reads the pixels at the hand. So each
// candidate threshold cuts the validation episodes' full-scene frames out, the model translates
// them against the store (eval-translation's V2T-ICON N = 5), and the threshold with the lowest
// median xyz error over all their frames (the mean of the datasets' medians) is written to the
// segmenter's calibration.json. Validation datasets only: never the held-out test seeds or arms.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace vicx {

struct CalibrateSegmenterOptions {
  std::string segmenter_dir, model_dir, store_dir;
  std::vector<std::string> datasets;  // validation datasets with full-scene frames (--rgb)
  std::vector<double> thresholds = {-1, 0, 0.5, 1, 1.5, 2, 3};
  int threads = 2;
  bool dry_run = false;
};

// Returns the report (Markdown); writes DIR/calibration.json unless dry_run.
absl::StatusOr<std::string> RunCalibrateSegmenter(const CalibrateSegmenterOptions& options);

}  // namespace vicx
