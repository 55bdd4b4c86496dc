// A fixed camera as plain data: the 3 x 4 matrix that takes a world point to pixels.
//
// The translator needs to know where the hand it translated appears in the frame (the gripper
// head crops there), but core must not depend on the simulator that owns the camera. The
// simulator writes its camera as this matrix (sim::Renderer::CameraMatrix) and the model records
// it; both project through ProjectPoint, so the two cannot disagree.
#pragma once

#include <array>
#include <optional>

namespace vicx {

// Row-major 3 x 4: (u w, v w, w) = P (x, y, z, 1), with u the column and v the row of the
// frames' top-down row order, in pixels of the frame size the matrix was made for.
using CameraMatrix = std::array<double, 12>;

// (column, row) of world point `p`; NaN for points at or behind the camera (w <= 0).
std::array<double, 2> ProjectPoint(const CameraMatrix& P, const std::array<double, 3>& p);

// Where the camera is (world): the point P maps to zero, C = -M^-1 p4 for P = [M | p4]; nullopt
// for a matrix with no finite centre (M singular: an affine camera).
std::optional<std::array<double, 3>> CameraCentre(const CameraMatrix& P);

}  // namespace vicx
