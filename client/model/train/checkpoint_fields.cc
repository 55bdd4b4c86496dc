#include "client/model/train/checkpoint_fields.h"

#include <cstring>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"

namespace vicx::train {

torch::Tensor StringTensor(const std::string& s) {
  torch::Tensor t = torch::empty({int64_t(s.size())}, torch::kUInt8);
  std::memcpy(t.data_ptr<uint8_t>(), s.data(), s.size());
  return t;
}

std::string TensorString(const torch::Tensor& t) {
  const torch::Tensor c = t.to(torch::kUInt8).contiguous();
  return std::string(reinterpret_cast<const char*>(c.data_ptr<uint8_t>()), size_t(c.numel()));
}

absl::Status ReadCheckpointTensor(torch::serialize::InputArchive& ar, const std::string& key,
                                  const std::string& path, torch::Tensor* t) {
  *t = torch::Tensor();
  if (!ar.try_read(key, *t)) {
    return absl::DataLossError(absl::StrCat("checkpoint '", path, "' lacks '", key, "'"));
  }
  return absl::OkStatus();
}

absl::Status ReadModuleParameters(torch::serialize::InputArchive& ar, torch::nn::Module& module,
                                  const std::string& prefix, const std::string& path) {
  torch::NoGradGuard no_grad;
  torch::Tensor t;
  for (auto& p : module.named_parameters()) {
    if (absl::Status st = ReadCheckpointTensor(ar, prefix + p.key(), path, &t); !st.ok()) return st;
    if (t.sizes() != p.value().sizes()) {
      return absl::DataLossError(
          absl::StrCat("checkpoint '", path, "': tensor '", p.key(), "' has the wrong shape"));
    }
    p.value().copy_(t);
  }
  return absl::OkStatus();
}

absl::Status CheckRunDefinition(const torch::Tensor& saved_tensor,
                                const std::map<std::string, std::string>& def,
                                const std::string& out, const std::string& path) {
  const nlohmann::json saved =
      nlohmann::json::parse(TensorString(saved_tensor), nullptr, /*allow_exceptions=*/false);
  if (!saved.is_object()) {
    return absl::DataLossError(absl::StrCat("checkpoint '", path, "' has a damaged definition"));
  }
  for (const auto& [flag, now] : def) {
    const auto it = saved.find(flag);
    const std::string was =
        it != saved.end() && it->is_string() ? it->get<std::string>() : "(unset)";
    if (was != now) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--", flag, ": the checkpoint in '", out, "' belongs to a run with ", flag, " = ", was,
          ", this one has ", now, "; rerun with the same value to resume, or use another --out"));
    }
  }
  return absl::OkStatus();
}

}  // namespace vicx::train
