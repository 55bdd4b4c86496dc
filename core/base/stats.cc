#include "core/base/stats.h"

#include <algorithm>
#include <cmath>

namespace vicx {

double SortedLinearQuantile(const std::vector<double>& sorted, double fraction) {
  if (sorted.empty()) return 0;
  const double pos = std::clamp(fraction, 0.0, 1.0) * double(sorted.size() - 1);
  const size_t lo = size_t(std::floor(pos)), hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (pos - double(lo)) * (sorted[hi] - sorted[lo]);
}

double LinearQuantile(std::vector<double> samples, double fraction) {
  std::sort(samples.begin(), samples.end());
  return SortedLinearQuantile(samples, fraction);
}

}  // namespace vicx
