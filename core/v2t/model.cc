#include "core/v2t/model.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/base/file_util.h"
#include "core/base/sha256.h"
#include "core/base/status_macros.h"

namespace vicx::v2t {
namespace {

using nlohmann::json;

// Bounds far beyond any model we train, there only to keep sizes from overflowing int.
constexpr int kMaxHidden = 16384;
constexpr int kMaxLayers = 256;
constexpr int kMaxRounds = 64;
constexpr int kMaxMlpRatio = 64;
constexpr int kMaxWindow = 100000;
constexpr int kMaxRefs = 1024;
constexpr int kMaxImageDim = 1 << 22;

absl::Status CheckRange(const char* field, int64_t v, int64_t lo, int64_t hi) {
  if (v < lo || v > hi) {
    return absl::InvalidArgumentError(
        absl::StrCat("architecture field '", field, "' = ", v, " is outside ", lo, "..", hi));
  }
  return absl::OkStatus();
}

bool IsSha256Hex(const std::string& s) {
  return s.size() == 64 && std::all_of(s.begin(), s.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

// A bare file name inside the model directory, so model.json cannot point elsewhere.
bool IsPlainFileName(const std::string& s) {
  return !s.empty() && s != "." && s != ".." && s.find('/') == std::string::npos &&
         s.find('\0') == std::string::npos;
}

absl::Status ValidateLayout(const ImageLayout& l, int image_dim) {
  for (const auto& [name, v] :
       {std::pair{"grid_h", l.grid_h}, std::pair{"grid_w", l.grid_w},
        std::pair{"patch_dim", l.patch_dim}, std::pair{"global_dim", l.global_dim}}) {
    if (v < 0 || v > kMaxImageDim) {
      return absl::InvalidArgumentError(
          absl::StrCat("image_layout field '", name, "' = ", v, " is outside 0..", kMaxImageDim));
    }
  }
  const int64_t total = int64_t(l.grid_h) * l.grid_w * l.patch_dim + l.global_dim;
  if (total != image_dim) {
    return absl::InvalidArgumentError(absl::StrCat(
        "image_layout ", l.grid_h, " x ", l.grid_w, " x ", l.patch_dim, " + ", l.global_dim, " = ",
        total, " disagrees with architecture image_dim ", image_dim));
  }
  return absl::OkStatus();
}

absl::Status ValidateBounds(const StateBounds& b) {
  for (int k = 0; k < kStateDim; ++k) {
    if (!std::isfinite(b.lo[k]) || !std::isfinite(b.hi[k]) || !(b.hi[k] > b.lo[k])) {
      return absl::InvalidArgumentError(absl::StrCat("state_bounds dimension ", k, ": lo ", b.lo[k],
                                                     ", hi ", b.hi[k], " (need finite, hi > lo)"));
    }
  }
  return absl::OkStatus();
}

// Field access for one JSON object; every error names the file and the dotted field path.
class Fields {
 public:
  Fields(const json& obj, std::string path, std::string prefix)
      : obj_(obj), path_(std::move(path)), prefix_(std::move(prefix)) {}

  absl::Status Bad(const std::string& field, const std::string& what) const {
    return absl::DataLossError(absl::StrCat(path_, ": field '", prefix_, field, "' ", what));
  }
  absl::StatusOr<const json*> Get(const std::string& field) const {
    const auto it = obj_.find(field);
    if (it == obj_.end()) return Bad(field, "is missing");
    return &*it;
  }
  absl::StatusOr<const json*> Object(const std::string& field) const {
    VICX_ASSIGN_OR_RETURN(const json* v, Get(field));
    if (!v->is_object()) return Bad(field, "is not an object");
    return v;
  }
  absl::StatusOr<std::string> String(const std::string& field) const {
    VICX_ASSIGN_OR_RETURN(const json* v, Get(field));
    if (!v->is_string()) return Bad(field, "is not a string");
    return v->get<std::string>();
  }
  absl::StatusOr<int64_t> Int(const std::string& field, int64_t lo, int64_t hi) const {
    VICX_ASSIGN_OR_RETURN(const json* v, Get(field));
    if (!v->is_number_integer()) return Bad(field, "is not an integer");
    // Unsigned values above INT64_MAX would wrap in get<int64_t>.
    if (v->is_number_unsigned() && v->get<uint64_t>() > uint64_t(hi)) {
      return Bad(field, absl::StrCat("= ", v->get<uint64_t>(), " is outside ", lo, "..", hi));
    }
    const int64_t x = v->get<int64_t>();
    if (x < lo || x > hi) return Bad(field, absl::StrCat("= ", x, " is outside ", lo, "..", hi));
    return x;
  }
  absl::StatusOr<double> Number(const std::string& field) const {
    VICX_ASSIGN_OR_RETURN(const json* v, Get(field));
    if (!v->is_number()) return Bad(field, "is not a number");
    const double x = v->get<double>();
    if (!std::isfinite(x)) return Bad(field, "is not finite");
    return x;
  }
  absl::StatusOr<std::vector<double>> Numbers(const std::string& field, size_t n) const {
    VICX_ASSIGN_OR_RETURN(const json* v, Get(field));
    if (!v->is_array() || v->size() != n) return Bad(field, absl::StrCat("is not a list of ", n));
    std::vector<double> out;
    for (const json& e : *v) {
      if (!e.is_number()) return Bad(field, "holds a non-number");
      out.push_back(e.get<double>());
      if (!std::isfinite(out.back())) return Bad(field, "holds a non-finite number");
    }
    return out;
  }

 private:
  const json& obj_;
  std::string path_, prefix_;
};

// model.json's "gripper_head"; without the free-text calibration, what ModelId hashes.
nlohmann::ordered_json GripperHeadJson(const GripperHead& h, bool with_calibration) {
  nlohmann::ordered_json j = {
      {"image_width", h.image_width},
      {"image_height", h.image_height},
      {"camera", std::vector<double>(h.camera.begin(), h.camera.end())},
      {"search_half_width", h.search_half_width},
      {"search_above", h.search_above},
      {"search_below", h.search_below},
      {"crop_width", h.crop_width},
      {"crop_height", h.crop_height},
      {"foreground_threshold", h.foreground_threshold},
      {"weights", h.weights},
      {"bias", h.bias},
  };
  if (with_calibration) j["calibration"] = h.calibration;
  return j;
}

absl::StatusOr<GripperHead> ParseGripperHead(const json& j, const std::string& path) {
  const Fields f(j, path, "gripper_head.");
  GripperHead h;
  h.enabled = true;
  for (const auto& [name, dst, lo, hi] :
       {std::tuple{"image_width", &h.image_width, 1, kMaxImageSide},
        {"image_height", &h.image_height, 1, kMaxImageSide},
        {"search_half_width", &h.search_half_width, 1, kMaxImageSide},
        {"search_above", &h.search_above, 0, kMaxImageSide},
        {"search_below", &h.search_below, 1, kMaxImageSide},
        {"crop_width", &h.crop_width, 1, kMaxImageSide},
        {"crop_height", &h.crop_height, 1, kMaxImageSide},
        {"foreground_threshold", &h.foreground_threshold, 0, 254}}) {
    VICX_ASSIGN_OR_RETURN(const int64_t v, f.Int(name, lo, hi));
    *dst = int(v);
  }
  VICX_ASSIGN_OR_RETURN(const std::vector<double> camera, f.Numbers("camera", h.camera.size()));
  std::copy(camera.begin(), camera.end(), h.camera.begin());
  VICX_ASSIGN_OR_RETURN(const std::vector<double> weights,
                        f.Numbers("weights", size_t(h.crop_width) * h.crop_height));
  h.weights.assign(weights.begin(), weights.end());
  VICX_ASSIGN_OR_RETURN(h.bias, f.Number("bias"));
  if (j.contains("calibration")) {
    VICX_ASSIGN_OR_RETURN(h.calibration, f.String("calibration"));
  }
  if (absl::Status st = ValidateGripperHead(h); !st.ok()) {
    return absl::DataLossError(absl::StrCat(path, ": ", st.message()));
  }
  return h;
}

absl::StatusOr<ModelMeta> ParseModelJson(const json& j, const std::string& path) {
  ModelMeta m;
  const Fields top(j, path, "");
  VICX_ASSIGN_OR_RETURN(const std::string format, top.String("format"));
  if (format != kModelFormat) return top.Bad("format", absl::StrCat("is not '", kModelFormat, "'"));
  VICX_ASSIGN_OR_RETURN(const json* version, top.Get("version"));
  if (!version->is_number_integer() || *version != kModelVersion) {
    return absl::FailedPreconditionError(absl::StrCat(path, ": unsupported model version ",
                                                      version->dump(), " (this build reads ",
                                                      kModelVersion, ")"));
  }

  VICX_ASSIGN_OR_RETURN(const json* arch_json, top.Object("architecture"));
  const Fields a(*arch_json, path, "architecture.");
  Architecture& arch = m.arch;
  for (const auto& [name, dst, lo, hi] : {std::tuple{"hidden", &arch.hidden, 2, kMaxHidden},
                                          {"heads", &arch.heads, 1, kMaxHidden},
                                          {"ref_layers", &arch.ref_layers, 1, kMaxLayers},
                                          {"temp_layers", &arch.temp_layers, 1, kMaxLayers},
                                          {"rounds", &arch.rounds, 1, kMaxRounds},
                                          {"mlp_ratio", &arch.mlp_ratio, 1, kMaxMlpRatio},
                                          {"window", &arch.window, 1, kMaxWindow},
                                          {"max_refs", &arch.max_refs, 0, kMaxRefs},
                                          {"image_dim", &arch.image_dim, 1, kMaxImageDim},
                                          {"state_dim", &arch.state_dim, kStateDim, kStateDim}}) {
    VICX_ASSIGN_OR_RETURN(const int64_t v, a.Int(name, lo, hi));
    *dst = int(v);
  }
  VICX_ASSIGN_OR_RETURN(arch.rope_base, a.Number("rope_base"));
  VICX_ASSIGN_OR_RETURN(arch.ln_eps, a.Number("ln_eps"));
  if (arch_json->contains("decoder_anchor")) {  // absent in models written before it existed
    VICX_ASSIGN_OR_RETURN(const std::string anchor, a.String("decoder_anchor"));
    if (anchor == "none") {
      arch.decoder_anchor = DecoderAnchor::kNone;
    } else if (anchor == "ref_mean") {
      arch.decoder_anchor = DecoderAnchor::kRefMean;
    } else {
      return absl::DataLossError(absl::StrCat(path, ": architecture field 'decoder_anchor' = '",
                                              anchor, "' is not none or ref_mean"));
    }
  }
  if (absl::Status st = ValidateArchitecture(arch); !st.ok()) {
    return absl::DataLossError(absl::StrCat(path, ": ", st.message()));
  }

  VICX_ASSIGN_OR_RETURN(m.encoder_id, top.String("encoder"));
  if (m.encoder_id.empty()) return top.Bad("encoder", "is empty");

  VICX_ASSIGN_OR_RETURN(const json* layout_json, top.Object("image_layout"));
  const Fields l(*layout_json, path, "image_layout.");
  for (const auto& [name, dst] : {std::pair{"grid_h", &m.layout.grid_h},
                                  {"grid_w", &m.layout.grid_w},
                                  {"patch_dim", &m.layout.patch_dim},
                                  {"global_dim", &m.layout.global_dim}}) {
    VICX_ASSIGN_OR_RETURN(const int64_t v, l.Int(name, 0, kMaxImageDim));
    *dst = int(v);
  }
  if (absl::Status st = ValidateLayout(m.layout, arch.image_dim); !st.ok()) {
    return absl::DataLossError(absl::StrCat(path, ": ", st.message()));
  }

  VICX_ASSIGN_OR_RETURN(const json* bounds_json, top.Object("state_bounds"));
  const Fields b(*bounds_json, path, "state_bounds.");
  VICX_ASSIGN_OR_RETURN(const std::vector<double> lo, b.Numbers("lo", kStateDim));
  VICX_ASSIGN_OR_RETURN(const std::vector<double> hi, b.Numbers("hi", kStateDim));
  for (int k = 0; k < kStateDim; ++k) {
    m.bounds.lo[k] = float(lo[k]);
    m.bounds.hi[k] = float(hi[k]);
  }
  if (absl::Status st = ValidateBounds(m.bounds); !st.ok()) {
    return absl::DataLossError(absl::StrCat(path, ": ", st.message()));
  }
  // The percentiles document how lo/hi were chosen; the engine needs only lo/hi.
  VICX_ASSIGN_OR_RETURN(const std::vector<double> pct, b.Numbers("percentiles", 2));
  if (!(pct[0] >= 0 && pct[0] < pct[1] && pct[1] <= 100)) {
    return b.Bad("percentiles", "must be [p_lo, p_hi] with 0 <= p_lo < p_hi <= 100");
  }

  VICX_ASSIGN_OR_RETURN(const json* weights_json, top.Object("weights"));
  const Fields w(*weights_json, path, "weights.");
  VICX_ASSIGN_OR_RETURN(m.weights_file, w.String("file"));
  if (!IsPlainFileName(m.weights_file)) return w.Bad("file", "is not a plain file name");
  VICX_ASSIGN_OR_RETURN(const json* size, w.Get("size"));
  if (!size->is_number_unsigned()) return w.Bad("size", "is not a non-negative integer");
  m.weights_size = size->get<uint64_t>();
  VICX_ASSIGN_OR_RETURN(m.weights_sha256, w.String("sha256"));
  if (!IsSha256Hex(m.weights_sha256)) return w.Bad("sha256", "is not 64 lower-case hex digits");

  if (j.contains("context_gate")) {  // optional: absent in models without a calibrated gate
    VICX_ASSIGN_OR_RETURN(const json* gate_json, top.Object("context_gate"));
    const Fields g(*gate_json, path, "context_gate.");
    m.gate.enabled = true;
    VICX_ASSIGN_OR_RETURN(m.gate.zero_similarity, g.Number("zero_similarity"));
    VICX_ASSIGN_OR_RETURN(m.gate.full_similarity, g.Number("full_similarity"));
    if (gate_json->contains("rerank_candidates")) {  // optional: absent before re-ranking
      VICX_ASSIGN_OR_RETURN(const int64_t n, g.Int("rerank_candidates", 0, kMaxRerankCandidates));
      m.gate.rerank_candidates = int(n);
    }
    if (gate_json->contains("rerank_spill_weight")) {  // optional: absent before the spill
      VICX_ASSIGN_OR_RETURN(m.gate.rerank_spill_weight, g.Number("rerank_spill_weight"));
    }
    if (gate_json->contains("rerank_mask_grow")) {  // optional: absent before arm masks
      VICX_ASSIGN_OR_RETURN(const int64_t g_cells,
                            g.Int("rerank_mask_grow", 0, kMaxRerankMaskGrow));
      m.gate.rerank_mask_grow = int(g_cells);
    }
    if (gate_json->contains("calibration")) {
      VICX_ASSIGN_OR_RETURN(m.gate.calibration, g.String("calibration"));
    }
    absl::Status st = ValidateContextGate(m.gate);
    if (st.ok()) st = ValidateSpillLayout(m.gate, m.layout);
    if (!st.ok()) {
      return absl::DataLossError(absl::StrCat(path, ": ", st.message()));
    }
  }

  if (j.contains("gripper_head")) {  // optional: absent in models without a fitted head
    VICX_ASSIGN_OR_RETURN(const json* head_json, top.Object("gripper_head"));
    VICX_ASSIGN_OR_RETURN(m.gripper, ParseGripperHead(*head_json, path));
  }

  VICX_ASSIGN_OR_RETURN(const json* training, top.Object("training"));
  m.training_json = training->dump();
  VICX_ASSIGN_OR_RETURN(m.git_revision, top.String("git_revision"));
  return m;
}

}  // namespace

const char* DecoderAnchorName(DecoderAnchor a) {
  return a == DecoderAnchor::kRefMean ? "ref_mean" : "none";
}

absl::Status ValidateArchitecture(const Architecture& a) {
  VICX_RETURN_IF_ERROR(CheckRange("hidden", a.hidden, 2, kMaxHidden));
  VICX_RETURN_IF_ERROR(CheckRange("heads", a.heads, 1, a.hidden));
  if (a.hidden % a.heads != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("architecture: hidden ", a.hidden, " is not a multiple of heads ", a.heads));
  }
  if ((a.hidden / a.heads) % 2 != 0) {
    return absl::InvalidArgumentError(absl::StrCat("architecture: head_dim ", a.hidden / a.heads,
                                                   " (hidden / heads) must be even for RoPE"));
  }
  VICX_RETURN_IF_ERROR(CheckRange("ref_layers", a.ref_layers, 1, kMaxLayers));
  VICX_RETURN_IF_ERROR(CheckRange("temp_layers", a.temp_layers, 1, kMaxLayers));
  VICX_RETURN_IF_ERROR(CheckRange("rounds", a.rounds, 1, kMaxRounds));
  VICX_RETURN_IF_ERROR(CheckRange("mlp_ratio", a.mlp_ratio, 1, kMaxMlpRatio));
  VICX_RETURN_IF_ERROR(CheckRange("window", a.window, 1, kMaxWindow));
  VICX_RETURN_IF_ERROR(CheckRange("max_refs", a.max_refs, 0, kMaxRefs));
  VICX_RETURN_IF_ERROR(CheckRange("image_dim", a.image_dim, 1, kMaxImageDim));
  VICX_RETURN_IF_ERROR(CheckRange("state_dim", a.state_dim, kStateDim, kStateDim));
  if (!std::isfinite(a.rope_base) || !(a.rope_base > 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("architecture field 'rope_base' = ", a.rope_base, " must be finite and > 1"));
  }
  if (!std::isfinite(a.ln_eps) || !(a.ln_eps > 0.0) || !(a.ln_eps < 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("architecture field 'ln_eps' = ", a.ln_eps, " must be in (0, 1)"));
  }
  return absl::OkStatus();
}

absl::Status ValidateContextGate(const ContextGate& g) {
  if (!g.enabled) return absl::OkStatus();
  if (!std::isfinite(g.zero_similarity) || !std::isfinite(g.full_similarity) ||
      !(g.zero_similarity >= -1.0) || !(g.full_similarity <= 1.0) ||
      !(g.zero_similarity < g.full_similarity)) {
    return absl::InvalidArgumentError(
        absl::StrCat("context_gate: zero_similarity ", g.zero_similarity, ", full_similarity ",
                     g.full_similarity, " (need -1 <= zero_similarity < full_similarity <= 1)"));
  }
  if (g.rerank_candidates < 0 || g.rerank_candidates > kMaxRerankCandidates) {
    return absl::InvalidArgumentError(absl::StrCat("context_gate: rerank_candidates ",
                                                   g.rerank_candidates, " is outside 0..",
                                                   kMaxRerankCandidates));
  }
  if (!(g.rerank_spill_weight >= 0 && g.rerank_spill_weight <= kMaxRerankSpillWeight)) {
    return absl::InvalidArgumentError(absl::StrCat("context_gate: rerank_spill_weight ",
                                                   g.rerank_spill_weight, " is outside 0..",
                                                   kMaxRerankSpillWeight));
  }
  if (g.rerank_mask_grow < 0 || g.rerank_mask_grow > kMaxRerankMaskGrow) {
    return absl::InvalidArgumentError(absl::StrCat("context_gate: rerank_mask_grow ",
                                                   g.rerank_mask_grow, " is outside 0..",
                                                   kMaxRerankMaskGrow));
  }
  return absl::OkStatus();
}

absl::Status ValidateSpillLayout(const ContextGate& g, const ImageLayout& l) {
  if (!g.enabled || g.rerank_spill_weight == 0 || l.patch_dim == 4) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat("context_gate: rerank_spill_weight needs patch_dim 4 (2 x 2 coverage "
                   "sub-cells per patch); the image layout has ",
                   l.patch_dim));
}

double ContextGateWeight(const ContextGate& g, double similarity) {
  if (!g.enabled) return 1.0;
  const double w = (similarity - g.zero_similarity) / (g.full_similarity - g.zero_similarity);
  return std::clamp(w, 0.0, 1.0);
}

std::string ModelId(const ModelMeta& m) {
  if (!m.gate.enabled && !m.gripper.enabled) return m.weights_sha256.substr(0, 16);
  // Written so that a gated model without a head keeps the id it had before heads existed.
  std::string key = m.weights_sha256;
  if (m.gate.enabled) {
    absl::StrAppendFormat(&key, " gate %.17g %.17g", m.gate.zero_similarity,
                          m.gate.full_similarity);
    if (m.gate.rerank_candidates > 0) absl::StrAppend(&key, " rerank ", m.gate.rerank_candidates);
    if (m.gate.rerank_spill_weight > 0)
      absl::StrAppendFormat(&key, " spill %.17g", m.gate.rerank_spill_weight);
    if (m.gate.rerank_mask_grow > 0) absl::StrAppend(&key, " mask ", m.gate.rerank_mask_grow);
  }
  if (m.gripper.enabled)
    absl::StrAppend(&key, " gripper ", GripperHeadJson(m.gripper, false).dump());
  return Sha256Hex(key).substr(0, 16);
}

absl::Status ValidateModelMeta(const ModelMeta& m) {
  VICX_RETURN_IF_ERROR(ValidateArchitecture(m.arch));
  VICX_RETURN_IF_ERROR(ValidateContextGate(m.gate));
  VICX_RETURN_IF_ERROR(ValidateGripperHead(m.gripper));
  if (m.encoder_id.empty()) return absl::InvalidArgumentError("model: encoder id is empty");
  VICX_RETURN_IF_ERROR(ValidateLayout(m.layout, m.arch.image_dim));
  VICX_RETURN_IF_ERROR(ValidateSpillLayout(m.gate, m.layout));
  VICX_RETURN_IF_ERROR(ValidateBounds(m.bounds));
  const std::string training = m.training_json.empty() ? "{}" : m.training_json;
  const json t = json::parse(training, nullptr, false);
  if (t.is_discarded() || !t.is_object()) {
    return absl::InvalidArgumentError("model: training_json is not a JSON object");
  }
  return absl::OkStatus();
}

absl::StatusOr<ModelMeta> DecodeModelJson(absl::string_view text, const std::string& path) {
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return absl::DataLossError(absl::StrCat("'", path, "' is not a valid JSON object"));
  }
  // Fields checks types before every get<>, but a json exception must never escape regardless.
  try {
    return ParseModelJson(j, path);
  } catch (const json::exception& e) {
    return absl::DataLossError(absl::StrCat(path, ": malformed model.json (", e.what(), ")"));
  }
}

absl::StatusOr<ModelMeta> ReadModelJson(const std::string& path) {
  VICX_ASSIGN_OR_RETURN(const std::string text, ReadFile(path));
  return DecodeModelJson(text, path);
}

absl::Status WriteModelJson(const std::string& path, const ModelMeta& m) {
  absl::Status st = ValidateModelMeta(m);
  if (st.ok() && !IsPlainFileName(m.weights_file)) {
    st = absl::InvalidArgumentError(
        absl::StrCat("weights file '", m.weights_file, "' is not a plain file name"));
  }
  if (st.ok() && !IsSha256Hex(m.weights_sha256)) {
    st = absl::InvalidArgumentError(
        absl::StrCat("weights sha256 '", m.weights_sha256, "' is not 64 lower-case hex digits"));
  }
  if (!st.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("writing '", path, "': ", st.message()));
  }
  using ojson = nlohmann::ordered_json;
  const Architecture& a = m.arch;
  ojson j = {
      {"format", kModelFormat},
      {"version", kModelVersion},
      {"architecture",
       {{"hidden", a.hidden},
        {"heads", a.heads},
        {"ref_layers", a.ref_layers},
        {"temp_layers", a.temp_layers},
        {"rounds", a.rounds},
        {"mlp_ratio", a.mlp_ratio},
        {"window", a.window},
        {"max_refs", a.max_refs},
        {"image_dim", a.image_dim},
        {"state_dim", a.state_dim},
        {"rope_base", a.rope_base},
        {"ln_eps", a.ln_eps},
        {"decoder_anchor", DecoderAnchorName(a.decoder_anchor)}}},
      {"encoder", m.encoder_id},
      {"image_layout",
       {{"grid_h", m.layout.grid_h},
        {"grid_w", m.layout.grid_w},
        {"patch_dim", m.layout.patch_dim},
        {"global_dim", m.layout.global_dim}}},
      {"state_bounds",
       {{"lo", std::vector<float>(m.bounds.lo.begin(), m.bounds.lo.end())},
        {"hi", std::vector<float>(m.bounds.hi.begin(), m.bounds.hi.end())},
        {"percentiles", {1, 99}}}},
      {"weights",
       {{"file", m.weights_file}, {"size", m.weights_size}, {"sha256", m.weights_sha256}}},
      {"training", ojson::parse(m.training_json.empty() ? "{}" : m.training_json, nullptr, false)},
      {"git_revision", m.git_revision},
  };
  if (m.gate.enabled) {
    j["context_gate"] = {{"zero_similarity", m.gate.zero_similarity},
                         {"full_similarity", m.gate.full_similarity},
                         {"rerank_candidates", m.gate.rerank_candidates},
                         {"rerank_spill_weight", m.gate.rerank_spill_weight},
                         {"rerank_mask_grow", m.gate.rerank_mask_grow},
                         {"calibration", m.gate.calibration}};
  }
  if (m.gripper.enabled) j["gripper_head"] = GripperHeadJson(m.gripper, true);
  return WriteFileAtomic(path, j.dump(2, ' ', false, ojson::error_handler_t::replace) + "\n");
}

std::vector<std::pair<std::string, std::vector<int64_t>>> ExpectedTensors(const Architecture& a) {
  const int64_t d = a.hidden, m = int64_t(a.mlp_ratio) * a.hidden;
  std::vector<std::pair<std::string, std::vector<int64_t>>> t = {
      {"query_proj.weight", {d, a.image_dim}},
      {"query_proj.bias", {d}},
      {"ref_proj.weight", {d, a.image_dim}},
      {"ref_proj.bias", {d}},
      {"state_proj.weight", {d, kStateDim}},
      {"state_proj.bias", {d}},
      {"ref_norm.weight", {d}},
      {"ref_norm.bias", {d}},
      {"temp_norm.weight", {d}},
      {"temp_norm.bias", {d}},
      {"fuse.weight", {d, 2 * d}},
      {"fuse.bias", {d}},
      {"decoder.weight", {kStateDim, d}},
      {"decoder.bias", {kStateDim}},
  };
  auto blocks = [&](const std::string& stack, int n) {
    for (int i = 0; i < n; ++i) {
      const std::string p = absl::StrCat(stack, ".", i, ".");
      t.push_back({p + "ln1.weight", {d}});
      t.push_back({p + "ln1.bias", {d}});
      t.push_back({p + "ln2.weight", {d}});
      t.push_back({p + "ln2.bias", {d}});
      t.push_back({p + "attn.qkv.weight", {3 * d, d}});
      t.push_back({p + "attn.qkv.bias", {3 * d}});
      t.push_back({p + "attn.out.weight", {d, d}});
      t.push_back({p + "attn.out.bias", {d}});
      t.push_back({p + "mlp.fc1.weight", {m, d}});
      t.push_back({p + "mlp.fc1.bias", {m}});
      t.push_back({p + "mlp.fc2.weight", {d, m}});
      t.push_back({p + "mlp.fc2.bias", {d}});
    }
  };
  blocks("ref_blocks", a.ref_layers);
  blocks("temp_blocks", a.temp_layers);
  std::sort(t.begin(), t.end());
  return t;
}

std::array<float, kStateDim> NormalizeState(const StateBounds& b, const RobotState& x) {
  std::array<float, kStateDim> s;
  for (int k = 0; k < kStateDim; ++k) s[k] = 2.0f * (x[k] - b.lo[k]) / (b.hi[k] - b.lo[k]) - 1.0f;
  return s;
}

RobotState DenormalizeState(const StateBounds& b, const std::array<float, kStateDim>& s) {
  RobotState x;
  for (int k = 0; k < kStateDim; ++k) x[k] = b.lo[k] + (s[k] + 1.0f) * (b.hi[k] - b.lo[k]) / 2.0f;
  return x;
}

}  // namespace vicx::v2t
