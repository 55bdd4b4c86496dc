// The task layer: randomised resets, success criteria and scripted experts.
//
// A Task is bound to a compiled model by *name* (bodies, sites, joints as in Meta-World), so
// the same code drives our generated scenes and Meta-World's own v3 MJCF files. A task never
// holds simulator state of its own beyond the parameters it drew at reset (goal positions),
// which it reports through params() so snapshots can restore them.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/rng.h"
#include "sim/scene_xml.h"
#include "sim/types.h"

namespace vicx::sim {

struct TaskInfo {
  std::string name;
  std::string metaworld_xml;  // file under a Meta-World assets dir (--scene-dir)
  Vec3 hand_init;
  Vec3 hand_low{-0.5, 0.40, 0.05};
  Vec3 hand_high{0.5, 1.0, 0.5};
  bool training = false;  // one of the paper's V2T-ICON training tasks
};

// Read access the task needs to the running simulation.
struct SimView {
  const mjModel* m;
  mjData* d;
  Vec3 hand() const;          // hand body position
  Vec3 tcp() const;           // mean of the two end-effector sites
  double finger_gap() const;  // distance between the two end-effector sites (m)
  // The gripper action of the last step (+1 closes, -1 opens), kept in the actuator's control.
  double grip_command() const { return d->ctrl[grip_actuator]; }
  Vec3 body_pos(int id) const {
    return {d->xpos[3 * id], d->xpos[3 * id + 1], d->xpos[3 * id + 2]};
  }
  Vec3 site_pos(int id) const {
    return {d->site_xpos[3 * id], d->site_xpos[3 * id + 1], d->site_xpos[3 * id + 2]};
  }
  Vec3 geom_pos(int id) const {
    return {d->geom_xpos[3 * id], d->geom_xpos[3 * id + 1], d->geom_xpos[3 * id + 2]};
  }
  int hand_id, right_ee_site, left_ee_site;
  int grip_actuator = 0;
};

class Task {
 public:
  virtual ~Task() = default;
  virtual const TaskInfo& info() const = 0;
  // Our own scene's objects for this task, in the given style.
  virtual SceneParts Parts(const SceneStyle& style) const = 0;
  // Resolves element names in `m`; errors name the missing element.
  virtual absl::Status Bind(const mjModel* m) = 0;
  // Draws the task's random parameters and places its objects (called after the hand reset).
  // Writes model fields (body/site positions) and qpos, then the caller runs mj_forward.
  virtual void Reset(mjModel* m, mjData* d, Rng& rng) = 0;
  // Success criterion after a step.
  virtual bool Success(const SimView& v) const = 0;
  // Scripted expert action for the current state.
  virtual Action Expert(const SimView& v) const = 0;
  // The parameters drawn at reset (goal positions and the like), for snapshots.
  virtual std::vector<double> params() const = 0;
  virtual absl::Status set_params(const std::vector<double>& p) = 0;
};

// Looks up an element id by name, or an error naming the element and its kind.
absl::StatusOr<int> FindId(const mjModel* m, mjtObj type, const char* name);

}  // namespace vicx::sim
