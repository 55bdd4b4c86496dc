// Small value types of the simulator: vectors, actions, step results.
#pragma once

#include <array>
#include <cmath>

namespace vicx::sim {

using Vec3 = std::array<double, 3>;
using Action = std::array<double, 4>;  // dx, dy, dz (x 1/100 m per step), gripper (+1 closes)

inline Vec3 Add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
inline Vec3 Sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline double Norm(const Vec3& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }
inline double NormXY(const Vec3& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1]); }
inline double Dist(const Vec3& a, const Vec3& b) { return Norm(Sub(a, b)); }
inline double DistXY(const Vec3& a, const Vec3& b) { return NormXY(Sub(a, b)); }

// The experts' move(from, to, p) = p * (to - from); the env clips the action to [-1, 1].
inline Action Move(const Vec3& from, const Vec3& to, double p, double grip) {
  return {p * (to[0] - from[0]), p * (to[1] - from[1]), p * (to[2] - from[2]), grip};
}

struct StepResult {
  bool success = false;    // the task's criterion holds after this step
  bool truncated = false;  // the 500-step cap is reached
  int step = 0;            // env steps taken since reset
  // MuJoCo raised a warning during this step (e.g. unstable simulation, which makes MuJoCo
  // reset the state silently); the rollout from here is not trustworthy.
  bool physics_warning = false;
};

}  // namespace vicx::sim
