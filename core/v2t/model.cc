#include "core/v2t/model.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/base/file_util.h"
#include "core/base/json_fields.h"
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

absl::StatusOr<ModelMeta> ParseModelJson(const json& j, const std::string& path) {
  ModelMeta m;
  const JsonFields top(j, path, "");
  VICX_ASSIGN_OR_RETURN(const std::string format, top.String("format"));
  if (format != kModelFormat) return top.Bad("format", absl::StrCat("is not '", kModelFormat, "'"));
  VICX_ASSIGN_OR_RETURN(const json* version, top.Get("version"));
  if (!version->is_number_integer() || *version != kModelVersion) {
    return absl::FailedPreconditionError(absl::StrCat(path, ": unsupported model version ",
                                                      version->dump(), " (this build reads ",
                                                      kModelVersion, ")"));
  }

  for (const char* moved : {"context_gate", "gripper_head"}) {
    if (j.contains(moved)) {
      return absl::FailedPreconditionError(absl::StrCat(
          path, ": holds '", moved,
          "', which now lives in calibration.json beside model.json; convert the directory "
          "with `vicx model upgrade --model DIR --store STORE` (STORE: the store its context gate "
          "was calibrated on)"));
    }
  }

  VICX_ASSIGN_OR_RETURN(const json* arch_json, top.Object("architecture"));
  const JsonFields a(*arch_json, path, "architecture.");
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
  const JsonFields l(*layout_json, path, "image_layout.");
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
  const JsonFields b(*bounds_json, path, "state_bounds.");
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
  const JsonFields w(*weights_json, path, "weights.");
  VICX_ASSIGN_OR_RETURN(m.weights_file, w.String("file"));
  if (!IsPlainFileName(m.weights_file)) return w.Bad("file", "is not a plain file name");
  VICX_ASSIGN_OR_RETURN(const json* size, w.Get("size"));
  if (!size->is_number_unsigned()) return w.Bad("size", "is not a non-negative integer");
  m.weights_size = size->get<uint64_t>();
  VICX_ASSIGN_OR_RETURN(m.weights_sha256, w.String("sha256"));
  if (!IsLowerHex(m.weights_sha256, 64)) return w.Bad("sha256", "is not 64 lower-case hex digits");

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

absl::Status ValidateModelMeta(const ModelMeta& m) {
  VICX_RETURN_IF_ERROR(ValidateArchitecture(m.arch));
  if (m.encoder_id.empty()) return absl::InvalidArgumentError("model: encoder id is empty");
  VICX_RETURN_IF_ERROR(ValidateLayout(m.layout, m.arch.image_dim));
  VICX_RETURN_IF_ERROR(ValidateBounds(m.bounds));
  const std::string training = m.training_json.empty() ? "{}" : m.training_json;
  const json t = json::parse(training, nullptr, false);
  if (t.is_discarded() || !t.is_object()) {
    return absl::InvalidArgumentError("model: training_json is not a JSON object");
  }
  return absl::OkStatus();
}

absl::StatusOr<ModelMeta> DecodeModelJson(absl::string_view text, const std::string& path) {
  return ParseJsonObject(text, path, ParseModelJson);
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
  if (st.ok() && !IsLowerHex(m.weights_sha256, 64)) {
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
