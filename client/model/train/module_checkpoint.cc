#include "client/model/train/module_checkpoint.h"

#include <cstdlib>
#include <sstream>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "client/model/train/checkpoint_fields.h"
#include "core/base/file_util.h"
#include "core/base/status_macros.h"

namespace vicx::train {

absl::Status SaveModuleCheckpoint(const std::string& path, const ModuleCheckpoint& c,
                                  torch::nn::Module& model, torch::optim::Optimizer& opt) {
  torch::serialize::OutputArchive ar;
  ar.write("version", torch::tensor(c.version, torch::kLong));
  ar.write("definition", StringTensor(nlohmann::json(c.definition).dump()));
  ar.write("step", torch::tensor(c.step, torch::kLong));
  ar.write("seconds", torch::tensor(c.seconds, torch::kDouble));
  for (const auto& p : model.named_parameters()) ar.write("model." + p.key(), p.value().detach());
  torch::serialize::OutputArchive opt_ar;
  opt.save(opt_ar);
  ar.write("optimizer", opt_ar);
  std::ostringstream os;
  ar.save_to(os);
  return WriteFileAtomic(path, os.str());
}

absl::Status LoadModuleCheckpoint(const std::string& path, const std::string& out,
                                  ModuleCheckpoint* c, torch::nn::Module& model,
                                  torch::optim::Optimizer& opt) {
  VICX_ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
  torch::serialize::InputArchive ar;
  try {
    ar.load_from(bytes.data(), bytes.size());
  } catch (const std::exception& e) {
    return absl::DataLossError(absl::StrCat("checkpoint '", path, "' is unreadable: ", e.what()));
  }
  auto read = [&](const std::string& key, torch::Tensor* t) {
    return ReadCheckpointTensor(ar, key, path, t);
  };
  torch::Tensor t;
  VICX_RETURN_IF_ERROR(read("version", &t));
  if (t.item<int64_t>() != c->version) {
    return absl::FailedPreconditionError(
        absl::StrCat("checkpoint '", path, "' has version ", t.item<int64_t>()));
  }
  VICX_RETURN_IF_ERROR(read("definition", &t));
  VICX_RETURN_IF_ERROR(CheckRunDefinition(t, c->definition, out, path));
  VICX_RETURN_IF_ERROR(read("step", &t));
  c->step = t.item<int64_t>();
  VICX_RETURN_IF_ERROR(read("seconds", &t));
  c->seconds = t.item<double>();
  VICX_RETURN_IF_ERROR(ReadModuleParameters(ar, model, "model.", path));
  torch::serialize::InputArchive opt_ar;
  if (!ar.try_read("optimizer", opt_ar))
    return absl::DataLossError(absl::StrCat("checkpoint '", path, "' lacks the optimizer"));
  try {
    opt.load(opt_ar);
  } catch (const std::exception& e) {
    return absl::DataLossError(
        absl::StrCat("checkpoint '", path, "': the optimizer state is unreadable: ", e.what()));
  }
  return absl::OkStatus();
}

absl::Status TrimLossCsv(const std::string& csv_path, const std::string& header, int64_t step) {
  std::string text = header;
  if (auto old = ReadFile(csv_path); old.ok()) {
    std::istringstream in(*old);
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      if (!line.empty() && std::atoll(line.c_str()) <= step) text += line + "\n";
    }
  }
  return WriteFileAtomic(csv_path, text);
}

std::vector<NamedTensor> ModuleTensors(torch::nn::Module& model) {
  std::vector<NamedTensor> out;
  for (const auto& p : model.named_parameters()) {
    torch::Tensor t = p.value().detach().to(torch::kFloat).contiguous();
    NamedTensor n;
    n.name = p.key();
    n.shape.assign(t.sizes().begin(), t.sizes().end());
    n.data.assign(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
    out.push_back(std::move(n));
  }
  return out;
}

}  // namespace vicx::train
