// The pose encoder's network in LibTorch, as core/encoders/pose_cnn.h runs it, to train.
//
// Layer names are the weights file's tensor names ("conv1.weight", ..., "head.bias"), so
// exporting is writing named_parameters() as they are.
#pragma once

#include <vector>

#include <torch/torch.h>

#include "core/base/safetensors.h"

namespace vicx::train {

class PoseCnnModuleImpl : public torch::nn::Module {
 public:
  PoseCnnModuleImpl();
  // x: [n, 1, 64, 64] mask coverages (PoseCnnInput) -> [n, 1, 32, 32] logits of the canonical
  // arm's silhouette coverage (the encoder applies the sigmoid).
  torch::Tensor forward(const torch::Tensor& x);
  std::vector<NamedTensor> Export();

 private:
  std::vector<torch::nn::Conv2d> down_;
  torch::nn::Conv2d up_{nullptr}, head_{nullptr};
};
TORCH_MODULE(PoseCnnModule);

}  // namespace vicx::train
