// What both trainers' checkpoints share: strings stored as tensors, reading one tensor with the
// file named in the error, and checking that a checkpoint belongs to the run being resumed.
//
// A run's definition is a flag -> value map (the flags that change what is computed); it is
// stored as JSON in the checkpoint, and a resume with any other value is refused naming the
// flag, so that one output directory never mixes two runs.
#pragma once

#include <map>
#include <string>

#include <torch/torch.h>

#include "absl/status/status.h"

namespace vicx::train {

torch::Tensor StringTensor(const std::string& s);
std::string TensorString(const torch::Tensor& t);

// Reads `key` into a fresh tensor (try_read set_()s a defined one in place, which would alias
// it); a missing key is DataLoss naming the checkpoint `path`.
absl::Status ReadCheckpointTensor(torch::serialize::InputArchive& ar, const std::string& key,
                                  const std::string& path, torch::Tensor* t);

// Copies every parameter of `module` from `prefix` + its name, checking shapes.
absl::Status ReadModuleParameters(torch::serialize::InputArchive& ar, torch::nn::Module& module,
                                  const std::string& prefix, const std::string& path);

// The run definition saved as `saved` (StringTensor of its JSON) against this run's `def`;
// `out` is the run directory, named in the refusal.
absl::Status CheckRunDefinition(const torch::Tensor& saved,
                                const std::map<std::string, std::string>& def,
                                const std::string& out, const std::string& path);

}  // namespace vicx::train
