// The checkpoint of a small network's training run (the pose encoder's, the arm segmenter's):
// one file holding a format version, the run definition (checkpoint_fields.h), the step, the
// seconds trained, the module's parameters and the AdamW state, written atomically; and the
// run's loss.csv trimmed to the checkpoint on resume, so a resumed run's log reads as an
// uninterrupted one's; and the trained parameters as the tensors of a weights file.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "absl/status/status.h"
#include "core/base/safetensors.h"

namespace vicx::train {

struct ModuleCheckpoint {
  int64_t version = 1;
  std::map<std::string, std::string> definition;
  int64_t step = 0;
  double seconds = 0;
};

absl::Status SaveModuleCheckpoint(const std::string& path, const ModuleCheckpoint& c,
                                  torch::nn::Module& model, torch::optim::Optimizer& opt);

// Restores `model` and `opt`; refuses a checkpoint of another version or run definition (the
// flag named, `out` the run directory) and fills c->step and c->seconds.
absl::Status LoadModuleCheckpoint(const std::string& path, const std::string& out,
                                  ModuleCheckpoint* c, torch::nn::Module& model,
                                  torch::optim::Optimizer& opt);

// The module's parameters as named float tensors (torch's names and layouts): what a small
// network's safetensors weights file holds.
std::vector<NamedTensor> ModuleTensors(torch::nn::Module& model);

// Rewrites `csv_path` as `header` plus its rows of steps <= `step` (the rest are redone).
absl::Status TrimLossCsv(const std::string& csv_path, const std::string& header, int64_t step);

}  // namespace vicx::train
