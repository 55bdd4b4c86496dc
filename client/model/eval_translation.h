// `vicx eval-translation`: how well videos become states, per task and embodiment.
//
// Held-out expert episodes (new seeds) are translated by V2T-ICON with N references, with no
// references (N = 0, same weights), and by the kNN baseline (the mean state of the top-N
// references), against a store of canonical frames. Each frame's prediction is compared with
// the state the simulator recorded: xyz error in mm and gripper error. The report groups tasks
// the model never trained on apart from the training tasks, because only the former say whether
// translation generalises.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace vicx {

struct EvalTranslationOptions {
  std::string model_dir;
  std::string store_dir;
  std::vector<std::string> datasets;  // held-out datasets, one embodiment each
  std::vector<std::string> tasks;     // empty: every task in the datasets
  int num_refs = 5;
  int overlap = 5;
  int threads = 2;
  // Grows (> 0) or shrinks (< 0) the arm in every query frame by this many pixels before
  // encoding (MorphArm), to measure how much of an embodiment gap is link thickness.
  int query_morph = 0;
  // A learned arm segmenter's directory: then the queries are the episodes' full-scene RGB frames
  // (collected with --rgb) cut out by it, instead of the simulator's exact masks: what the
  // segmenter costs in translation, measured on the same videos.
  std::string segmenter_dir;
  // The segmenter's logit threshold for this run instead of its calibration's (NaN: its own).
  double segmenter_threshold = std::numeric_limits<double>::quiet_NaN();
  std::string report_json;  // written atomically when non-empty
  bool progress = true;
};

// Runs the evaluation; returns the report as Markdown tables.
absl::StatusOr<std::string> RunEvalTranslation(const EvalTranslationOptions& options);

}  // namespace vicx
