// Order statistics of measured samples, shared by the tools that report them.
//
// Linear interpolation between the closest ranks (numpy's default percentile), for latency
// percentiles and calibration thresholds. (eval-translation's error tables keep their own
// nearest-rank quantile, so their published figures stay comparable across stops.)
#pragma once

#include <vector>

namespace vicx {

// The `fraction` quantile (0 = min, 0.5 = median, 1 = max) of `sorted` (ascending), linearly
// interpolated; 0 for no samples.
double SortedLinearQuantile(const std::vector<double>& sorted, double fraction);

// The same of unsorted samples (sorts a copy).
double LinearQuantile(std::vector<double> samples, double fraction);

}  // namespace vicx
