// PLACEHOLDER: door-close is being implemented; replace this whole file.
#include "sim/tasks/task_util.h"

namespace vicx::sim {
namespace {

class DoorClose : public Task {
 public:
  const TaskInfo& info() const override { return info_; }
  SceneParts Parts(const SceneStyle&) const override { return {}; }
  absl::Status Bind(const mjModel*) override { return absl::UnimplementedError("door-close: not implemented"); }
  void Reset(mjModel*, mjData*, Rng&) override {}
  bool Success(const SimView&) const override { return false; }
  Action Expert(const SimView&) const override { return {0, 0, 0, 0}; }
  std::vector<double> params() const override { return {}; }
  absl::Status set_params(const std::vector<double>&) override { return absl::OkStatus(); }

 private:
  TaskInfo info_{"door-close", "", {0, 0.6, 0.2}};
};

}  // namespace

std::unique_ptr<Task> MakeDoorClose() { return std::make_unique<DoorClose>(); }

}  // namespace vicx::sim
