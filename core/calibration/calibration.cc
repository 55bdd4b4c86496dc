#include "core/calibration/calibration.h"

#include <unistd.h>

#include <filesystem>
#include <system_error>
#include <tuple>
#include <vector>

#include <spdlog/spdlog.h>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/base/file_util.h"
#include "core/base/json_fields.h"
#include "core/base/safetensors.h"
#include "core/base/sha256.h"
#include "core/base/status_macros.h"
#include "core/calibration/rerank.h"
#include "core/encoders/arm_mask.h"

namespace vicx::calib {
namespace {

using nlohmann::json;
using ojson = nlohmann::ordered_json;

constexpr char kHeadWeights[] = "gripper_head.weights";
constexpr char kTensorsPrefix[] = "calibration-";
constexpr char kTensorsSuffix[] = ".safetensors";

bool IsStoreId(const std::string& s) { return IsLowerHex(s, 16); }

// The head's values in the order the model id has always hashed them (weights included).
ojson HeadJson(const GripperHead& h, bool with_weights) {
  ojson j = {
      {"image_width", h.image_width},
      {"image_height", h.image_height},
      {"camera", std::vector<double>(h.camera.begin(), h.camera.end())},
      {"search_half_width", h.search_half_width},
      {"search_above", h.search_above},
      {"search_below", h.search_below},
      {"crop_width", h.crop_width},
      {"crop_height", h.crop_height},
      {"foreground_threshold", h.foreground_threshold},
  };
  if (with_weights) j["weights"] = h.weights;
  j["bias"] = h.bias;
  return j;
}

absl::StatusOr<std::string> EncodeHeadTensors(const GripperHead& h) {
  return EncodeSafetensors({{kHeadWeights, {h.crop_height, h.crop_width}, h.weights}}, {});
}

absl::StatusOr<Calibration> ParseCalibration(const json& j, const std::string& path) {
  const JsonFields top(j, path, "");
  VICX_ASSIGN_OR_RETURN(const std::string format, top.String("format"));
  if (format != kCalibrationFormat) {
    return top.Bad("format", absl::StrCat("is not '", kCalibrationFormat, "'"));
  }
  VICX_ASSIGN_OR_RETURN(const json* version, top.Get("version"));
  if (!version->is_number_integer() || *version != kCalibrationVersion) {
    return absl::FailedPreconditionError(absl::StrCat(path, ": unsupported calibration version ",
                                                      version->dump(), " (this build reads ",
                                                      kCalibrationVersion, ")"));
  }
  Calibration c;
  if (top.Has("context_gate")) {
    VICX_ASSIGN_OR_RETURN(const json* g, top.Object("context_gate"));
    VICX_ASSIGN_OR_RETURN(c.gate, ContextGateFromJson(*g, path, "context_gate."));
    VICX_ASSIGN_OR_RETURN(const json* store, top.Object("store"));
    const JsonFields s(*store, path, "store.");
    VICX_ASSIGN_OR_RETURN(c.store_id, s.String("id"));
    if (!IsStoreId(c.store_id)) return s.Bad("id", "is not 16 lower-case hex digits");
    VICX_ASSIGN_OR_RETURN(const json* grid, s.Object("arm_mask"));
    const JsonFields g2(*grid, path, "store.arm_mask.");
    VICX_ASSIGN_OR_RETURN(const int64_t w, g2.Int("width", 0, kMaxArmMaskSize));
    VICX_ASSIGN_OR_RETURN(const int64_t h, g2.Int("height", 0, kMaxArmMaskSize));
    if ((w == 0) != (h == 0)) {
      return g2.Bad("width", "and 'height' must both be 0 (a store without masks) or both not");
    }
    c.store_mask_width = int(w);
    c.store_mask_height = int(h);
  } else if (top.Has("store")) {
    return top.Bad("store", "is there without a 'context_gate' (it records the gate's store)");
  }
  if (top.Has("window_agreement")) {
    VICX_ASSIGN_OR_RETURN(const json* w, top.Object("window_agreement"));
    const JsonFields wf(*w, path, "window_agreement.");
    c.window.enabled = true;
    VICX_ASSIGN_OR_RETURN(c.window.max_median_m, wf.Number("max_median_m"));
    if (wf.Has("calibration")) {
      VICX_ASSIGN_OR_RETURN(c.window.calibration, wf.String("calibration"));
    }
    if (absl::Status st = ValidateWindowAgreement(c.window); !st.ok()) {
      return wf.Bad("max_median_m", absl::StrCat("is outside (0, ", kMaxWindowMedianM, "] m"));
    }
  }
  if (top.Has("gripper_head")) {
    VICX_ASSIGN_OR_RETURN(const json* h, top.Object("gripper_head"));
    VICX_ASSIGN_OR_RETURN(c.gripper, GripperHeadGeometryFromJson(*h, path, "gripper_head."));
    VICX_ASSIGN_OR_RETURN(const json* t, top.Object("tensors"));
    const JsonFields tf(*t, path, "tensors.");
    VICX_ASSIGN_OR_RETURN(c.tensors_file, tf.String("file"));
    if (!IsPlainFileName(c.tensors_file) || !absl::StartsWith(c.tensors_file, kTensorsPrefix) ||
        !absl::EndsWith(c.tensors_file, kTensorsSuffix)) {
      return tf.Bad("file", "is not a calibration-*.safetensors file name");
    }
    VICX_ASSIGN_OR_RETURN(const json* size, tf.Get("size"));
    if (!size->is_number_unsigned()) return tf.Bad("size", "is not a non-negative integer");
    c.tensors_size = size->get<uint64_t>();
    VICX_ASSIGN_OR_RETURN(c.tensors_sha256, tf.String("sha256"));
    if (!IsLowerHex(c.tensors_sha256, 64)) {
      return tf.Bad("sha256", "is not 64 lower-case hex digits");
    }
  } else if (top.Has("tensors")) {
    return top.Bad("tensors", "is there without a 'gripper_head' (it holds the head's weights)");
  }
  return c;
}

}  // namespace

void SetCalibratedStore(const ReferenceStore& store, Calibration* c) {
  c->store_id = store.id();
  c->store_mask_width = store.mask_width();
  c->store_mask_height = store.mask_height();
}

absl::Status ValidateCalibration(const Calibration& c) {
  VICX_RETURN_IF_ERROR(ValidateContextGate(c.gate));
  VICX_RETURN_IF_ERROR(ValidateWindowAgreement(c.window));
  VICX_RETURN_IF_ERROR(ValidateGripperHead(c.gripper));
  if (!c.gate.enabled) return absl::OkStatus();
  if (!IsStoreId(c.store_id)) {
    return absl::InvalidArgumentError(
        absl::StrCat("calibration: store id '", c.store_id, "' is not 16 lower-case hex digits"));
  }
  if (c.store_mask_width < 0 || c.store_mask_width > kMaxArmMaskSize || c.store_mask_height < 0 ||
      c.store_mask_height > kMaxArmMaskSize ||
      (c.store_mask_width == 0) != (c.store_mask_height == 0)) {
    return absl::InvalidArgumentError(absl::StrCat("calibration: store arm mask grid ",
                                                   c.store_mask_width, " x ", c.store_mask_height,
                                                   " is not a grid"));
  }
  return absl::OkStatus();
}

absl::StatusOr<ContextGate> ContextGateFromJson(const json& j, const std::string& path,
                                                const std::string& prefix) {
  const JsonFields g(j, path, prefix);
  ContextGate gate;
  gate.enabled = true;
  VICX_ASSIGN_OR_RETURN(gate.zero_similarity, g.Number("zero_similarity"));
  VICX_ASSIGN_OR_RETURN(gate.full_similarity, g.Number("full_similarity"));
  if (g.Has("rerank_candidates")) {  // optional: absent before re-ranking
    VICX_ASSIGN_OR_RETURN(const int64_t n, g.Int("rerank_candidates", 0, kMaxRerankCandidates));
    gate.rerank_candidates = int(n);
  }
  if (g.Has("rerank_spill_weight")) {  // optional: absent before the spill
    VICX_ASSIGN_OR_RETURN(gate.rerank_spill_weight, g.Number("rerank_spill_weight"));
  }
  if (g.Has("rerank_mask_grow")) {  // optional: absent before arm masks
    VICX_ASSIGN_OR_RETURN(const int64_t cells, g.Int("rerank_mask_grow", 0, kMaxRerankMaskGrow));
    gate.rerank_mask_grow = int(cells);
  }
  if (g.Has("full_distance_m") || g.Has("zero_distance_m")) {  // optional: absent before them
    VICX_ASSIGN_OR_RETURN(gate.full_distance_m, g.Number("full_distance_m"));
    VICX_ASSIGN_OR_RETURN(gate.zero_distance_m, g.Number("zero_distance_m"));
  }
  if (g.Has("calibration")) {
    VICX_ASSIGN_OR_RETURN(gate.calibration, g.String("calibration"));
  }
  if (absl::Status st = ValidateContextGate(gate); !st.ok()) {
    return absl::DataLossError(absl::StrCat(path, ": ", st.message()));
  }
  return gate;
}

absl::StatusOr<GripperHead> GripperHeadGeometryFromJson(const json& j, const std::string& path,
                                                        const std::string& prefix) {
  const JsonFields f(j, path, prefix);
  GripperHead h;
  h.enabled = true;
  for (const auto& [name, dst, lo, hi] :
       {std::tuple{"image_width", &h.image_width, 1, kMaxImageSide},
        {"image_height", &h.image_height, 1, kMaxImageSide},
        {"search_half_width", &h.search_half_width, 1, kMaxHeadGeometry},
        {"search_above", &h.search_above, 0, kMaxHeadGeometry},
        {"search_below", &h.search_below, 1, kMaxHeadGeometry},
        {"crop_width", &h.crop_width, 1, kMaxHeadGeometry},
        {"crop_height", &h.crop_height, 1, kMaxHeadGeometry},
        {"foreground_threshold", &h.foreground_threshold, 0, 254}}) {
    VICX_ASSIGN_OR_RETURN(const int64_t v, f.Int(name, lo, hi));
    *dst = int(v);
  }
  VICX_ASSIGN_OR_RETURN(const std::vector<double> camera, f.Numbers("camera", h.camera.size()));
  std::copy(camera.begin(), camera.end(), h.camera.begin());
  VICX_ASSIGN_OR_RETURN(h.bias, f.Number("bias"));
  if (f.Has("calibration")) {
    VICX_ASSIGN_OR_RETURN(h.calibration, f.String("calibration"));
  }
  // The weights are checked once they are read (DecodeCalibrationTensors): all but them here.
  GripperHead geometry = h;
  geometry.weights.assign(size_t(h.crop_width) * size_t(h.crop_height), 0.f);
  if (absl::Status st = ValidateGripperHead(geometry); !st.ok()) {
    return absl::DataLossError(absl::StrCat(path, ": ", st.message()));
  }
  return h;
}

absl::StatusOr<Calibration> DecodeCalibrationJson(absl::string_view text, const std::string& path) {
  return ParseJsonObject(text, path, ParseCalibration);
}

absl::Status DecodeCalibrationTensors(absl::string_view bytes, const std::string& path,
                                      Calibration* c) {
  if (bytes.size() != c->tensors_size) {
    return absl::DataLossError(absl::StrCat("'", path, "' is ", bytes.size(),
                                            " bytes but calibration.json records ", c->tensors_size,
                                            " (truncated or replaced?)"));
  }
  if (const std::string sha = Sha256Hex(bytes); sha != c->tensors_sha256) {
    return absl::DataLossError(absl::StrCat("'", path, "' has sha256 ", sha,
                                            " but calibration.json records ", c->tensors_sha256));
  }
  VICX_ASSIGN_OR_RETURN(std::vector<NamedTensor> tensors, DecodeSafetensors(bytes, path));
  const std::vector<int64_t> shape = {c->gripper.crop_height, c->gripper.crop_width};
  if (tensors.size() != 1 || tensors[0].name != kHeadWeights || tensors[0].shape != shape) {
    return absl::DataLossError(absl::StrCat("'", path, "' must hold exactly '", kHeadWeights,
                                            "' of shape [", shape[0], ", ", shape[1], "]"));
  }
  c->gripper.weights = std::move(tensors[0].data);
  if (absl::Status st = ValidateGripperHead(c->gripper); !st.ok()) {
    return absl::DataLossError(absl::StrCat(path, ": ", st.message()));
  }
  return absl::OkStatus();
}

absl::StatusOr<Calibration> ReadCalibration(const std::string& model_dir) {
  const std::string path = JoinPath(model_dir, kCalibrationJson);
  if (!PathExists(path)) return Calibration();
  VICX_ASSIGN_OR_RETURN(const std::string text, ReadFile(path));
  VICX_ASSIGN_OR_RETURN(Calibration c, DecodeCalibrationJson(text, path));
  if (c.gripper.enabled) {
    const std::string tensors = JoinPath(model_dir, c.tensors_file);
    std::error_code ec;
    const uintmax_t size = std::filesystem::file_size(tensors, ec);
    if (!ec && size != c.tensors_size) {  // refused unread; an unreadable file fails below
      return absl::DataLossError(absl::StrCat("'", tensors, "' is ", size,
                                              " bytes but calibration.json records ",
                                              c.tensors_size, " (truncated or replaced?)"));
    }
    VICX_ASSIGN_OR_RETURN(const std::string bytes, ReadFile(tensors));
    VICX_RETURN_IF_ERROR(DecodeCalibrationTensors(bytes, tensors, &c));
  }
  if (absl::Status st = ValidateCalibration(c); !st.ok()) {
    return absl::DataLossError(absl::StrCat(path, ": ", st.message()));
  }
  return c;
}

absl::Status WriteCalibration(const std::string& model_dir, const Calibration& in) {
  const std::string path = JoinPath(model_dir, kCalibrationJson);
  if (absl::Status st = ValidateCalibration(in); !st.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("writing '", path, "': ", st.message()));
  }
  Calibration c = in;
  ojson j = {{"format", kCalibrationFormat}, {"version", kCalibrationVersion}};
  if (c.gate.enabled) {
    j["store"] = {{"id", c.store_id},
                  {"arm_mask", {{"width", c.store_mask_width}, {"height", c.store_mask_height}}}};
    j["context_gate"] = {{"zero_similarity", c.gate.zero_similarity},
                         {"full_similarity", c.gate.full_similarity},
                         {"rerank_candidates", c.gate.rerank_candidates},
                         {"rerank_spill_weight", c.gate.rerank_spill_weight},
                         {"rerank_mask_grow", c.gate.rerank_mask_grow}};
    if (ChecksAgreement(c.gate)) {
      j["context_gate"]["full_distance_m"] = c.gate.full_distance_m;
      j["context_gate"]["zero_distance_m"] = c.gate.zero_distance_m;
    }
    j["context_gate"]["calibration"] = c.gate.calibration;
  }
  if (c.window.enabled) {
    j["window_agreement"] = {{"max_median_m", c.window.max_median_m},
                             {"calibration", c.window.calibration}};
  }
  c.tensors_file.clear();
  if (c.gripper.enabled) {
    ojson head = HeadJson(c.gripper, /*with_weights=*/false);
    head["calibration"] = c.gripper.calibration;
    j["gripper_head"] = head;
    VICX_ASSIGN_OR_RETURN(const std::string bytes, EncodeHeadTensors(c.gripper));
    const std::string sha = Sha256Hex(bytes);
    c.tensors_file = absl::StrCat(kTensorsPrefix, sha.substr(0, 16), kTensorsSuffix);
    VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(model_dir, c.tensors_file), bytes));
    j["tensors"] = {{"file", c.tensors_file}, {"size", bytes.size()}, {"sha256", sha}};
  }
  if (c.empty()) {
    if (PathExists(path) && ::unlink(path.c_str()) != 0) {
      return absl::InternalError(absl::StrCat("cannot remove '", path, "'"));
    }
  } else {
    VICX_RETURN_IF_ERROR(
        WriteFileAtomic(path, j.dump(2, ' ', false, ojson::error_handler_t::replace) + "\n"));
  }
  // Weights files the new calibration.json does not name are stale.
  VICX_ASSIGN_OR_RETURN(const std::vector<std::string> names, ListDir(model_dir));
  for (const std::string& name : names) {
    if (absl::StartsWith(name, kTensorsPrefix) && absl::EndsWith(name, kTensorsSuffix) &&
        name != c.tensors_file) {
      const std::string stale = JoinPath(model_dir, name);
      if (::unlink(stale.c_str()) != 0) spdlog::warn("cannot remove stale '{}'", stale);
    }
  }
  return absl::OkStatus();
}

absl::Status CheckCalibrationStore(const Calibration& c, const ReferenceStore& store) {
  if (!c.gate.enabled) return absl::OkStatus();
  if (ReRanksOnMasks(c.gate) && store.mask_width() > 0 &&
      (store.mask_width() != c.store_mask_width || store.mask_height() != c.store_mask_height)) {
    return absl::FailedPreconditionError(
        absl::StrCat("the context gate's re-ranking grows candidates by ", c.gate.rerank_mask_grow,
                     " cells of the ", c.store_mask_width, " x ", c.store_mask_height,
                     " arm-mask grid it was calibrated on, but the store keeps ",
                     store.mask_width(), " x ", store.mask_height(),
                     " masks: recalibrate on this store (vicx calibrate-gate) or rebuild "
                     "it with --arm-mask-size ",
                     c.store_mask_width));
  }
  if (ReRanksOnMasks(c.gate) && store.mask_width() == 0) {
    spdlog::warn(
        "the model's context gate re-ranks on arm masks, which the reference store does not "
        "keep; it re-ranks on the patch grids instead (rebuild the store with `vicx index "
        "build` to get them)");
  }
  if (c.store_id != store.id()) {
    spdlog::warn(
        "the model's context gate was calibrated on store {}, this store is {}: its thresholds "
        "are percentiles of similarities to that store's references; if they changed (not "
        "only added), recalibrate with `vicx calibrate-gate`",
        c.store_id, store.id());
  }
  return absl::OkStatus();
}

std::string ModelId(const v2t::ModelMeta& m, const Calibration& c) {
  if (!c.gate.enabled && !c.window.enabled && !c.gripper.enabled) {
    return m.weights_sha256.substr(0, 16);
  }
  // The same key as when both lived in model.json, so a converted model keeps its id; a gated
  // model without a head keeps the id it had before heads existed.
  std::string key = m.weights_sha256;
  if (c.gate.enabled) {
    absl::StrAppendFormat(&key, " gate %.17g %.17g", c.gate.zero_similarity,
                          c.gate.full_similarity);
    if (c.gate.rerank_candidates > 0) absl::StrAppend(&key, " rerank ", c.gate.rerank_candidates);
    if (c.gate.rerank_spill_weight > 0)
      absl::StrAppendFormat(&key, " spill %.17g", c.gate.rerank_spill_weight);
    if (c.gate.rerank_mask_grow > 0) absl::StrAppend(&key, " mask ", c.gate.rerank_mask_grow);
    if (ChecksAgreement(c.gate)) {
      absl::StrAppendFormat(&key, " agree %.17g %.17g", c.gate.full_distance_m,
                            c.gate.zero_distance_m);
    }
  }
  if (c.window.enabled) absl::StrAppendFormat(&key, " window %.17g", c.window.max_median_m);
  if (c.gripper.enabled) {
    absl::StrAppend(&key, " gripper ", HeadJson(c.gripper, /*with_weights=*/true).dump());
  }
  return Sha256Hex(key).substr(0, 16);
}

std::string DescribeCalibration(const Calibration& c) {
  if (c.empty()) return "no calibration";
  std::string out;
  if (c.gate.enabled) {
    const ContextGate& g = c.gate;
    absl::StrAppendFormat(
        &out, "context gate %.5f..%.5f (%s; calibrated on store %s)", g.zero_similarity,
        g.full_similarity,
        g.rerank_candidates > 0
            ? absl::StrFormat("re-ranking %d candidates, spill weight %g, %s", g.rerank_candidates,
                              g.rerank_spill_weight,
                              g.rerank_mask_grow > 0
                                  ? absl::StrFormat("arm masks grown %d cells", g.rerank_mask_grow)
                                  : std::string("patch grids"))
            : std::string("no re-ranking"),
        c.store_id);
    if (ChecksAgreement(g)) {
      absl::StrAppendFormat(&out, ", agreement %.1f..%.1f mm", 1000 * g.full_distance_m,
                            1000 * g.zero_distance_m);
    }
  }
  if (c.window.enabled) {
    absl::StrAppendFormat(&out, "%swindow agreement %.1f mm", out.empty() ? "" : ", ",
                          1000 * c.window.max_median_m);
  }
  if (c.gripper.enabled) {
    absl::StrAppendFormat(&out, "%sgripper head %dx%d crop for %dx%d frames",
                          out.empty() ? "" : ", ", c.gripper.crop_width, c.gripper.crop_height,
                          c.gripper.image_width, c.gripper.image_height);
  }
  return out;
}

}  // namespace vicx::calib
