#include "core/calibration/window_agreement.h"

#include "absl/strings/str_cat.h"
#include "core/base/stats.h"

namespace vicx::calib {

absl::Status ValidateWindowAgreement(const WindowAgreement& a) {
  if (!a.enabled) return absl::OkStatus();
  if (!(a.max_median_m > 0 && a.max_median_m <= kMaxWindowMedianM)) {
    return absl::InvalidArgumentError(
        absl::StrCat("window_agreement.max_median_m: ", a.max_median_m, " is outside (0, ",
                     kMaxWindowMedianM, "]"));
  }
  return absl::OkStatus();
}

double WindowMedianDistance(std::vector<double> distances_m) {
  if (distances_m.empty()) return 0;
  return LinearQuantile(std::move(distances_m), 0.5);
}

bool WindowTrusted(const WindowAgreement& a, const std::vector<double>& distances_m) {
  if (!a.enabled || distances_m.empty()) return true;
  return WindowMedianDistance(distances_m) <= a.max_median_m;
}

}  // namespace vicx::calib
