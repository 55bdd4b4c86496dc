#include "sim/task_registry.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "sim/tasks/task_util.h"

namespace vicx::sim {
namespace {

struct Entry {
  const char* name;
  std::unique_ptr<Task> (*make)();
  bool evaluation;  // in the paper's Table 1 (training tasks are flagged by TaskInfo::training)
};

constexpr Entry kTasks[] = {
    {"reach", &MakeReach, false},
    {"drawer-open", &MakeDrawerOpen, true},
    {"basketball", &MakeBasketball, false},
    {"button-press", &MakeButtonPress, true},
    {"button-press-topdown", &MakeButtonPressTopdown, true},
    {"coffee-button", &MakeCoffeeButton, true},
    {"door-close", &MakeDoorClose, true},
    {"drawer-close", &MakeDrawerClose, true},
    {"faucet-close", &MakeFaucetClose, true},
    {"faucet-open", &MakeFaucetOpen, true},
    {"handle-press", &MakeHandlePress, true},
    {"sweep-soccer-into-hole", &MakeSweepSoccerIntoHole, false},
    {"workspace-sweep", &MakeWorkspaceSweep, false},
    {"gripper-sweep", &MakeGripperSweep, false},
};

}  // namespace

std::vector<std::string> AllTaskNames() {
  std::vector<std::string> out;
  for (const Entry& e : kTasks) out.push_back(e.name);
  return out;
}

std::vector<std::string> MetaWorldTaskNames() {
  std::vector<std::string> out;
  for (const Entry& e : kTasks) {
    if (!e.make()->info().metaworld_xml.empty()) out.push_back(e.name);
  }
  return out;
}

std::vector<std::string> TrainingTaskNames() {
  std::vector<std::string> out;
  for (const Entry& e : kTasks) {
    if (e.make()->info().training) out.push_back(e.name);
  }
  return out;
}

std::vector<std::string> EvaluationTaskNames() {
  std::vector<std::string> out;
  for (const Entry& e : kTasks) {
    if (e.evaluation) out.push_back(e.name);
  }
  return out;
}

absl::StatusOr<std::unique_ptr<Task>> MakeTask(const std::string& name) {
  for (const Entry& e : kTasks) {
    if (name == e.name) return e.make();
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown task '", name, "' (known: ", absl::StrJoin(AllTaskNames(), ", "), ")"));
}

}  // namespace vicx::sim
