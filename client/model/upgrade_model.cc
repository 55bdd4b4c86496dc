#include "client/model/upgrade_model.h"

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/base/file_util.h"
#include "core/base/json_fields.h"
#include "core/base/status_macros.h"
#include "core/calibration/calibration.h"
#include "core/data/store.h"
#include "core/v2t/model.h"

namespace vicx {
namespace {

using nlohmann::json;

// An old model.json split into the network's part and the calibration it held.
struct Split {
  json network;
  calib::Calibration calibration;
};

absl::StatusOr<Split> SplitModelJson(const json& j, const std::string& path) {
  Split s;
  s.network = j;
  s.network.erase("context_gate");
  s.network.erase("gripper_head");
  const JsonFields top(j, path, "");
  calib::Calibration& c = s.calibration;
  if (top.Has("context_gate")) {
    VICX_ASSIGN_OR_RETURN(const json* g, top.Object("context_gate"));
    VICX_ASSIGN_OR_RETURN(c.gate, calib::ContextGateFromJson(*g, path, "context_gate."));
  }
  if (top.Has("gripper_head")) {
    VICX_ASSIGN_OR_RETURN(const json* h, top.Object("gripper_head"));
    VICX_ASSIGN_OR_RETURN(c.gripper, calib::GripperHeadGeometryFromJson(*h, path, "gripper_head."));
    const JsonFields head(*h, path, "gripper_head.");
    VICX_ASSIGN_OR_RETURN(
        const std::vector<double> weights,
        head.Numbers("weights", size_t(c.gripper.crop_width) * size_t(c.gripper.crop_height)));
    c.gripper.weights.assign(weights.begin(), weights.end());
  }
  return s;
}

}  // namespace

absl::StatusOr<UpgradeModelResult> UpgradeModel(const UpgradeModelOptions& o) {
  const std::string path = JoinPath(o.model_dir, v2t::kModelJson);
  VICX_ASSIGN_OR_RETURN(const std::string text, ReadFile(path));
  VICX_ASSIGN_OR_RETURN(Split split, ParseJsonObject(text, path, SplitModelJson));
  UpgradeModelResult r;
  r.gate = split.calibration.gate.enabled;
  r.gripper_head = split.calibration.gripper.enabled;
  if (!r.gate && !r.gripper_head) {  // current already: the file must read as it is
    VICX_ASSIGN_OR_RETURN(const v2t::ModelMeta meta, v2t::ReadModelJson(path));
    VICX_ASSIGN_OR_RETURN(const calib::Calibration c, calib::ReadCalibration(o.model_dir));
    r.model_id = calib::ModelId(meta, c);
    return r;
  }
  VICX_ASSIGN_OR_RETURN(const v2t::ModelMeta meta,
                        v2t::DecodeModelJson(split.network.dump(), path));
  if (r.gate) {
    if (o.store_dir.empty()) {
      return absl::InvalidArgumentError(
          "--store: the model has a context gate; name the store it was calibrated on");
    }
    if (absl::Status st = calib::ValidateSpillLayout(split.calibration.gate, meta.layout);
        !st.ok()) {
      return absl::DataLossError(absl::StrCat(path, ": ", st.message()));
    }
    VICX_ASSIGN_OR_RETURN(const std::unique_ptr<ReferenceStore> store,
                          ReferenceStore::Open(o.store_dir, /*verify_checksums=*/false));
    calib::SetCalibratedStore(*store, &split.calibration);
  }
  VICX_RETURN_IF_ERROR(calib::WriteCalibration(o.model_dir, split.calibration));
  VICX_RETURN_IF_ERROR(v2t::WriteModelJson(path, meta));
  r.converted = true;
  r.model_id = calib::ModelId(meta, split.calibration);
  return r;
}

}  // namespace vicx
