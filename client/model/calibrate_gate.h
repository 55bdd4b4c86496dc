// `vicx calibrate-gate`: sets a model's context gate from a validation set of its own embodiment.
//
// The gate (calib::ContextGate) decides, per frame, how far V2T-ICON's output is trusted over the
// mean state of the frame's references, by how similar those references are to the frame. Its
// two thresholds are percentiles of that similarity over held-out episodes of the embodiment
// and tasks the model was trained on: frames as familiar as most training frames keep the
// network's output, frames stranger than nearly all of them fall back to their references.
// The gate also checks the network against its references: two more percentiles, of the
// distance between the network's hand and its references' mean over the same frames, where it
// stops being trusted whole and not at all.
// Only the model's calibration.json changes (atomically; its gripper head is kept), recording
// the store it was calibrated on; model.json and the weights are not touched.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/calibration/context_gate.h"

namespace vicx {

struct CalibrateGateOptions {
  std::string model_dir;
  std::string store_dir;
  std::vector<std::string> datasets;  // validation episodes (not in the store)
  int num_refs = 5;
  double full_percentile = 5.0;  // frames below it get less than the full network output
  double zero_percentile = 0.1;  // frames at or below it get the references' mean state
  // Frames at or below zero_similarity get the references, among this many nearest, that overlap
  // them best (calib::ContextGate::rerank_candidates); 0: their nearest.
  int rerank_candidates = 200;
  // The re-ranking subtracts this many times a candidate's spill from its overlap
  // (calib::ContextGate::rerank_spill_weight); 0: the overlap alone. 0.35 was chosen on
  // industrial-arm validation episodes.
  double rerank_spill_weight = 0.35;
  // Cells the re-ranking grows a candidate's arm mask by for the spill, scoring on the store's
  // arm masks instead of the patch grids (calib::ContextGate::rerank_mask_grow); 0: the patch
  // grids. 6 (pixels of the 224 x 224 masks) was chosen on industrial-arm validation episodes.
  int rerank_mask_grow = 6;
  // Percentiles of the network-to-references distance over the validation frames: at and
  // beyond the zero one the references' mean is used (calib::ContextGate::zero_distance_m).
  bool agreement = true;  // false: the distance is not checked
  double full_distance_percentile = 95.0;
  double zero_distance_percentile = 99.9;
  int threads = 2;
  bool write = true;  // false: report only
  bool progress = true;
};

struct GateCalibration {
  calib::ContextGate gate;
  int64_t frames = 0;
  double median_similarity = 0;
  double median_distance_m = 0;  // the network's hand from its references' mean
};

absl::StatusOr<GateCalibration> CalibrateGate(const CalibrateGateOptions& options);

}  // namespace vicx
