// Names of the simulator's tasks and their factory.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "sim/task.h"

namespace vicx::sim {

// All task names, training tasks first, then the paper's 9 evaluation tasks (drawer-open is
// both), then our own stress scene, then the task-free calibration motion (workspace-sweep).
std::vector<std::string> AllTaskNames();
std::vector<std::string> TrainingTaskNames();    // reach, drawer-open, basketball
std::vector<std::string> EvaluationTaskNames();  // the paper's Table 1
std::vector<std::string> MetaWorldTaskNames();   // all but our stress scene (--scene-dir)
absl::StatusOr<std::unique_ptr<Task>> MakeTask(const std::string& name);

}  // namespace vicx::sim
