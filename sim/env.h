// The simulation environment: one task in one scene, with Meta-World's action semantics.
//
// Step semantics (metaworld-facts.md): clip the 4-D action to [-1, 1]; mocap += a[0:3] / 100,
// clipped to the task's hand bounds; mocap quaternion fixed; gripper ctrl = [a3, -a3]; five
// physics steps of 0.0025 s; at most 500 steps per episode. The robot state V2T-ICON predicts
// is hand xyz plus the normalised gripper opening. Same seed -> bit-identical rollout.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "sim/embodiment.h"
#include "sim/task.h"
#include "sim/types.h"

namespace vicx::sim {

inline constexpr int kFrameSkip = 5;
inline constexpr int kMaxEpisodeSteps = 500;
inline constexpr int kResetHoldSteps = 50;

struct EnvOptions {
  std::string task = "reach";
  Embodiment embodiment = Embodiment::kCanonical;
  // When set, load Meta-World's own MJCF from this directory (the task's metaworld_xml file)
  // instead of generating our scene. Its arm is Meta-World's Sawyer, so the embodiment must be
  // metaworld, and metaworld needs this set (CheckSceneKind).
  std::string scene_dir;
  // Offscreen buffer size the model is compiled with (must cover the render resolution).
  int offwidth = 640;
  int offheight = 480;
};

// The file of `task`'s scene in Meta-World's assets directory `scene_dir`. Errors name
// --scene-dir: the task has no Meta-World scene (our own stress task), or the file is missing.
absl::StatusOr<std::string> MetaWorldScenePath(const std::string& scene_dir,
                                               const std::string& task);

// Everything needed to continue a rollout bit-identically from this point.
struct Snapshot {
  double time = 0;
  int step = 0;
  uint64_t seed = 0;
  bool succeeded = false;
  int success_step = -1;
  std::vector<double> qpos, qvel, act, ctrl, qacc_warmstart, mocap_pos, mocap_quat;
  std::vector<double> body_pos, site_pos;  // model fields the task may move at reset
  std::vector<double> task_params;
};

class Env {
 public:
  static absl::StatusOr<std::unique_ptr<Env>> Create(const EnvOptions& options);
  ~Env();
  Env(const Env&) = delete;
  Env& operator=(const Env&) = delete;

  // Resets robot and objects from `seed`.
  void Reset(uint64_t seed);
  StepResult Step(const Action& action);

  RobotState State() const;
  Vec3 Hand() const { return view().hand(); }
  Vec3 Tcp() const { return view().tcp(); }
  Action ExpertAction() const { return task_->Expert(view()); }
  bool Success() const { return task_->Success(view()); }

  int step() const { return step_; }
  bool succeeded() const { return succeeded_; }  // success at any step so far
  int success_step() const { return success_step_; }
  uint64_t seed() const { return seed_; }

  Snapshot Save() const;
  absl::Status Restore(const Snapshot& s);

  const mjModel* model() const { return m_; }
  mjData* data() const { return d_; }
  const Task& task() const { return *task_; }
  const EnvOptions& options() const { return options_; }
  SimView view() const;

 private:
  Env() = default;
  absl::Status Bind();
  void SetMocap(const Vec3& pos);

  EnvOptions options_;
  std::unique_ptr<Task> task_;
  mjModel* m_ = nullptr;
  mjData* d_ = nullptr;
  int mocap_id_ = -1, hand_id_ = -1, weld_id_ = -1;
  int rclaw_id_ = -1, lclaw_id_ = -1, ree_site_ = -1, lee_site_ = -1;
  int ract_ = -1, lact_ = -1;
  std::vector<int> arm_qpos_;  // qpos addresses of right_j0..6
  // The compiled body and site positions: every reset starts from them, so a reset never
  // depends on where the previous episode placed the objects.
  std::vector<double> body_pos0_, site_pos0_;
  uint64_t seed_ = 0;
  int step_ = 0;
  bool succeeded_ = false;
  int success_step_ = -1;
};

// Loads a model from an in-memory MJCF string; the error names the first XML problem.
absl::StatusOr<mjModel*> LoadModelFromString(const std::string& xml);

}  // namespace vicx::sim
