// `vicx model upgrade`: converts a model directory written before calibration.json existed.
//
// Such a model.json holds the context gate ("context_gate") and the gripper head
// ("gripper_head", its 400 weights as JSON numbers) beside the network. The upgrade moves both
// into calibration.json (the head's weights into its safetensors file) and rewrites model.json
// without them; the weights file is not touched and the model id stays what it was. A gate's
// thresholds were calibrated on a store that the old file does not record: `store` names it
// (required when the model has a gate), and its id and arm-mask grid are recorded.
// calibration.json is written before model.json (replacing any calibration.json there: the old
// model.json's sections are what the model was served with), so an interrupted upgrade is
// finished by running it again.
#pragma once

#include <string>

#include "absl/status/statusor.h"

namespace vicx {

struct UpgradeModelOptions {
  std::string model_dir;
  std::string store_dir;  // the store the gate was calibrated on
};

struct UpgradeModelResult {
  bool converted = false;  // false: the directory was already current
  bool gate = false, gripper_head = false;
  std::string model_id;  // calib::ModelId, the same before and after
};

absl::StatusOr<UpgradeModelResult> UpgradeModel(const UpgradeModelOptions& options);

}  // namespace vicx
