// The pose encoder in LibTorch: the network core/encoders/pose_cnn.h runs, as a module to train.
//
// Layer names are the weights file's tensor names ("conv1.weight", ..., "embed.bias"), so
// exporting is writing named_parameters() as they are.
#pragma once

#include <vector>

#include <torch/torch.h>

#include "core/base/safetensors.h"

namespace vicx::train {

struct PoseCnnOutput {
  torch::Tensor patches;  // [n, 8, 16, 16]
  torch::Tensor global;   // [n, 256], L2-normalised
};

class PoseCnnModuleImpl : public torch::nn::Module {
 public:
  PoseCnnModuleImpl();
  // x: [n, 1, 64, 64] mask coverages (PoseCnnInput).
  PoseCnnOutput forward(const torch::Tensor& x);
  std::vector<NamedTensor> Export();

 private:
  std::vector<torch::nn::Conv2d> trunk_;  // each followed by ReLU
  torch::nn::Conv2d patch_{nullptr}, embed_{nullptr};
};
TORCH_MODULE(PoseCnnModule);

}  // namespace vicx::train
