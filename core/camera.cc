#include "core/camera.h"

#include <cmath>

namespace vicx {

std::array<double, 2> ProjectPoint(const CameraMatrix& P, const std::array<double, 3>& p) {
  double h[3];
  for (int r = 0; r < 3; ++r) {
    h[r] = P[4 * r] * p[0] + P[4 * r + 1] * p[1] + P[4 * r + 2] * p[2] + P[4 * r + 3];
  }
  if (!(h[2] > 0)) return {std::nan(""), std::nan("")};
  return {h[0] / h[2], h[1] / h[2]};
}

}  // namespace vicx
