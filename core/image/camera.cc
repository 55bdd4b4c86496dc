#include "core/image/camera.h"

#include <cmath>

#include <Eigen/Dense>

namespace vicx {

std::array<double, 2> ProjectPoint(const CameraMatrix& P, const std::array<double, 3>& p) {
  double h[3];
  for (int r = 0; r < 3; ++r) {
    h[r] = P[4 * r] * p[0] + P[4 * r + 1] * p[1] + P[4 * r + 2] * p[2] + P[4 * r + 3];
  }
  if (!(h[2] > 0)) return {std::nan(""), std::nan("")};
  return {h[0] / h[2], h[1] / h[2]};
}

std::optional<std::array<double, 3>> CameraCentre(const CameraMatrix& P) {
  Eigen::Matrix3d m;
  Eigen::Vector3d p4;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) = P[size_t(4 * r + c)];
    p4(r) = P[size_t(4 * r + 3)];
  }
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(m);
  if (!lu.isInvertible()) return std::nullopt;
  const Eigen::Vector3d c = -lu.solve(p4);
  return std::array<double, 3>{c(0), c(1), c(2)};
}

}  // namespace vicx
