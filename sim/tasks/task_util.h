// Helpers shared by the task implementations: sampling and placing objects by id.
#pragma once

#include <memory>
#include <vector>

#include <mujoco/mujoco.h>

#include "absl/status/status.h"
#include "core/base/rng.h"
#include "sim/task.h"

namespace vicx::sim {

inline Vec3 UniformVec(Rng& rng, const Vec3& lo, const Vec3& hi) {
  return {rng.Uniform(lo[0], hi[0]), rng.Uniform(lo[1], hi[1]), rng.Uniform(lo[2], hi[2])};
}

// Places a free joint's body at `pos` with identity orientation and zero velocity.
void SetFreeJointPos(const mjModel* m, mjData* d, int joint, const Vec3& pos);
// Sets a hinge/slide joint's position and zeroes its velocity.
void SetJointQpos(const mjModel* m, mjData* d, int joint, double q);
void SetBodyPos(mjModel* m, int body, const Vec3& pos);
void SetSitePos(mjModel* m, int site, const Vec3& pos);
absl::Status ParamsToVec(const std::vector<double>& p, Vec3* out);

// One factory per task file.
std::unique_ptr<Task> MakeReach();
std::unique_ptr<Task> MakeDrawerOpen();
std::unique_ptr<Task> MakeDrawerClose();
std::unique_ptr<Task> MakeBasketball();
std::unique_ptr<Task> MakeButtonPress();
std::unique_ptr<Task> MakeButtonPressTopdown();
std::unique_ptr<Task> MakeCoffeeButton();
std::unique_ptr<Task> MakeDoorClose();
std::unique_ptr<Task> MakeFaucetOpen();
std::unique_ptr<Task> MakeFaucetClose();
std::unique_ptr<Task> MakeHandlePress();
std::unique_ptr<Task> MakeSweepSoccerIntoHole();
std::unique_ptr<Task> MakeWorkspaceSweep();
std::unique_ptr<Task> MakeGripperSweep();

}  // namespace vicx::sim
