// `vicx calibrate-agreement`: sets a model's window agreement check from validation videos.
//
// The check (calib::WindowAgreement) hands a model window to its references when the median
// distance between the network's hand and its references' mean over the window's frames exceeds
// a limit. The limit is a percentile of that median over the windows of validation videos of
// the arms the model is meant to serve (its training arm and held-out arms of the embodiment
// family), times 1 + margin: with the default (the largest, plus half), it never fires on
// them, and fires only where the network is off throughout a window, as on an arm unlike every
// one it was trained on. Only calibration.json changes (atomically; the gate and the gripper
// head are kept); the check reads no similarity, so no store is recorded for it.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/calibration/window_agreement.h"

namespace vicx {

struct CalibrateAgreementOptions {
  std::string model_dir;
  std::string store_dir;
  std::vector<std::string> datasets;  // validation episodes (not in the store)
  int num_refs = 5;
  double percentile = 100;  // of the validation windows' medians
  double margin = 0.5;      // the limit is that percentile times 1 + margin
  int threads = 2;
  bool write = true;  // false: report only
  bool progress = true;
};

struct DatasetWindows {
  std::string dataset;
  int64_t windows = 0;
  double median_m = 0, p99_m = 0, max_m = 0;  // of the windows' median distances
};

struct AgreementCalibration {
  calib::WindowAgreement check;
  std::vector<DatasetWindows> datasets;
};

absl::StatusOr<AgreementCalibration> CalibrateAgreement(const CalibrateAgreementOptions& options);

}  // namespace vicx
