#include "client/model/calibrate_segmenter.h"

#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "client/model/eval_translation.h"
#include "core/base/file_util.h"
#include "core/base/status_macros.h"
#include "core/segmenter/arm_segmenter.h"

namespace vicx {
namespace {

constexpr char kMethod[] = "V2T-ICON N=5";

// The mean over the report's embodiments of the "all" median xyz error of kMethod.
absl::StatusOr<double> MedianError(const std::string& report_path) {
  VICX_ASSIGN_OR_RETURN(std::string text, ReadFile(report_path));
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.contains("groups")) {
    return absl::InternalError(absl::StrCat(report_path, ": not an eval-translation report"));
  }
  double sum = 0;
  int n = 0;
  for (const nlohmann::json& g : j["groups"]) {
    if (g.value("group", "") == "all" && g.value("method", "") == kMethod) {
      sum += g.value("xyz_median_mm", 0.0);
      ++n;
    }
  }
  if (n == 0) return absl::InternalError(absl::StrCat(report_path, ": no '", kMethod, "' rows"));
  return sum / n;
}

}  // namespace

absl::StatusOr<std::string> RunCalibrateSegmenter(const CalibrateSegmenterOptions& o) {
  if (o.thresholds.empty()) return absl::InvalidArgumentError("--thresholds: at least one");
  for (double t : o.thresholds) {
    if (!(std::abs(t) <= kArmSegmenterMaxThreshold))
      return absl::InvalidArgumentError("--thresholds: each must be within -20..20");
  }
  VICX_ASSIGN_OR_RETURN(std::unique_ptr<ArmSegmenter> seg, ArmSegmenter::Load(o.segmenter_dir));
  const std::string scratch = JoinPath(o.segmenter_dir, ".calibrate-report.json");
  std::string md = absl::StrFormat(
      "## Segmenter threshold: %s (%s), model %s, store %s, validation %s\n\n"
      "| logit threshold | V2T-ICON N=5 median xyz (mm) |\n|---:|---:|\n",
      o.segmenter_dir, seg->sha256().substr(0, 16), o.model_dir, o.store_dir,
      absl::StrJoin(o.datasets, ","));
  double best = std::numeric_limits<double>::infinity(), best_t = 0;
  std::vector<std::string> rows;
  for (double t : o.thresholds) {
    EvalTranslationOptions e;
    e.model_dir = o.model_dir;
    e.store_dir = o.store_dir;
    e.datasets = o.datasets;
    e.threads = o.threads;
    e.segmenter_dir = o.segmenter_dir;
    e.segmenter_threshold = t;
    e.report_json = scratch;
    e.progress = false;
    VICX_RETURN_IF_ERROR(RunEvalTranslation(e).status());
    VICX_ASSIGN_OR_RETURN(const double err, MedianError(scratch));
    absl::StrAppend(&md, absl::StrFormat("| %g | %.2f |\n", t, err));
    rows.push_back(absl::StrFormat("%g: %.2f mm", t, err));
    if (err < best) best = err, best_t = t;
  }
  (void)RemoveAll(scratch);
  absl::StrAppend(&md, absl::StrFormat("\nchosen: %g (%.2f mm)%s\n", best_t, best,
                                       o.dry_run ? " (dry run: nothing written)" : ""));
  if (!o.dry_run) {
    ArmSegmenterCalibration c;
    c.logit_threshold = best_t;
    c.chosen_on = absl::StrCat("vicx calibrate-segmenter: lowest V2T-ICON N=5 median xyz error of ",
                               o.model_dir, " on ", absl::StrJoin(o.datasets, ","), " (",
                               absl::StrJoin(rows, ", "), ")");
    VICX_RETURN_IF_ERROR(WriteArmSegmenterCalibration(o.segmenter_dir, seg->sha256(), c));
  }
  return md;
}

}  // namespace vicx
