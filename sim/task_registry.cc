#include "sim/task_registry.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "sim/tasks/task_util.h"

namespace vicx::sim {
namespace {

struct Entry {
  const char* name;
  std::unique_ptr<Task> (*make)();
  bool training, evaluation;
};

constexpr Entry kTasks[] = {
    {"reach", &MakeReach, true, false},
    {"drawer-open", &MakeDrawerOpen, true, true},
    {"basketball", &MakeBasketball, true, false},
    {"button-press", &MakeButtonPress, false, true},
    {"button-press-topdown", &MakeButtonPressTopdown, false, true},
    {"coffee-button", &MakeCoffeeButton, false, true},
    {"door-close", &MakeDoorClose, false, true},
    {"drawer-close", &MakeDrawerClose, false, true},
    {"faucet-close", &MakeFaucetClose, false, true},
    {"faucet-open", &MakeFaucetOpen, false, true},
    {"handle-press", &MakeHandlePress, false, true},
    {"sweep-soccer-into-hole", &MakeSweepSoccerIntoHole, false, false},
};

}  // namespace

std::vector<std::string> AllTaskNames() {
  std::vector<std::string> out;
  for (const Entry& e : kTasks) out.push_back(e.name);
  return out;
}

std::vector<std::string> TrainingTaskNames() {
  std::vector<std::string> out;
  for (const Entry& e : kTasks) {
    if (e.training) out.push_back(e.name);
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
