// A model's calibration: what is set after training, kept beside model.json and its weights.
//
// model.json and model.safetensors hold the network, which training alone writes. Three things
// are fitted later, without touching the weights: the context gate with its re-ranking (`vicx
// calibrate-gate`, core/calibration/context_gate.h), the window agreement check (`vicx
// calibrate-agreement`, core/calibration/window_agreement.h) and the gripper head (`vicx
// fit-gripper`, core/calibration/gripper_head.h). They live in DIR/calibration.json, optional, with
// the head's weights in a safetensors file it names (calibration-HASH.safetensors, size and sha256
// recorded like the model's weights). The gate's thresholds are percentiles of similarities to
// one store's entries and its mask grow counts cells of that store's arm-mask grid, so the file
// records that store (its id and mask grid); the translator checks it against the store it is
// served with (CheckCalibrationStore). The model id covers the weights and the calibration.
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/calibration/context_gate.h"
#include "core/calibration/gripper_head.h"
#include "core/calibration/window_agreement.h"
#include "core/data/store.h"
#include "core/v2t/model.h"

namespace vicx::calib {

inline constexpr char kCalibrationJson[] = "calibration.json";
inline constexpr char kCalibrationFormat[] = "vicx-v2t-calibration";
inline constexpr int kCalibrationVersion = 1;

struct Calibration {
  ContextGate gate;        // "context_gate"; disabled when absent
  WindowAgreement window;  // "window_agreement"; disabled when absent
  GripperHead gripper;     // "gripper_head"; disabled when absent
  // The store the gate was calibrated on ("store", required with a gate): ReferenceStore::id()
  // and its arm-mask grid (0 x 0: none).
  std::string store_id;
  int store_mask_width = 0, store_mask_height = 0;
  // The head's weights file as calibration.json records it (set by reading and writing).
  std::string tensors_file;
  uint64_t tensors_size = 0;
  std::string tensors_sha256;

  bool empty() const { return !gate.enabled && !window.enabled && !gripper.enabled; }
};

// Records `store` as the one the gate is calibrated on (`vicx calibrate-gate`).
void SetCalibratedStore(const ReferenceStore& store, Calibration* c);

// Gate and head valid, and a gate's store record well-formed (16 hex digits, a mask grid within
// 0..kMaxArmMaskSize).
absl::Status ValidateCalibration(const Calibration& c);

// Reads DIR/calibration.json and the weights file it names (size and sha256 checked). A model
// directory without calibration.json has an empty calibration. Errors name the file and field.
absl::StatusOr<Calibration> ReadCalibration(const std::string& model_dir);
// The JSON alone (the head's weights are left empty, its tensors record filled in); `path`
// names it in errors. What ReadCalibration and the fuzzers parse.
absl::StatusOr<Calibration> DecodeCalibrationJson(absl::string_view text, const std::string& path);
// The head's weights from the bytes of the file `c` records: size, sha256, the one tensor
// "gripper_head.weights" of shape [crop_height, crop_width].
absl::Status DecodeCalibrationTensors(absl::string_view bytes, const std::string& path,
                                      Calibration* c);

// Validates `c` and writes DIR/calibration.json (and the head's weights file first, named by its
// content, so that a crash between the two leaves the old pair readable; weights files no longer
// named are removed). An empty calibration removes the files.
absl::Status WriteCalibration(const std::string& model_dir, const Calibration& c);

// Against the store a translator serves with the calibration: a gate re-ranking on arm masks of
// another grid than it was calibrated on is FAILED_PRECONDITION (its grow counts cells of that
// grid); another store id (references added, or rebuilt) or a store without masks (the patch
// grids are read instead) are served with a logged warning.
absl::Status CheckCalibrationStore(const Calibration& c, const ReferenceStore& store);

// The model's short identity in server info, metrics and run logs: the first 16 hex digits of
// the weights' sha256, or, with a gate, a window check or a head (which change its outputs), of
// the sha256 of the weights' sha256, the gate's and the check's settings and the head's values.
std::string ModelId(const v2t::ModelMeta& meta, const Calibration& c);

// One line for the load log: what the calibration does.
std::string DescribeCalibration(const Calibration& c);

// The sections as JSON objects, for `vicx model upgrade`, which moves them out of model.json files
// written before calibration.json: the gate, and the head without its weights (`prefix` is the
// dotted path in errors, e.g. "context_gate.").
absl::StatusOr<ContextGate> ContextGateFromJson(const nlohmann::json& j, const std::string& path,
                                                const std::string& prefix);
absl::StatusOr<GripperHead> GripperHeadGeometryFromJson(const nlohmann::json& j,
                                                        const std::string& path,
                                                        const std::string& prefix);

}  // namespace vicx::calib
