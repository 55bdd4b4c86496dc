// The arm segmenter's network in LibTorch, as core/segmenter/arm_segmenter.h runs it, to train.
//
// Layer names are the weights file's tensor names ("enc1.weight", ..., "head.bias"), so
// exporting is writing named_parameters() as they are.
#pragma once

#include <vector>

#include <torch/torch.h>

#include "core/base/safetensors.h"

namespace vicx::train {

class ArmSegmenterModuleImpl : public torch::nn::Module {
 public:
  ArmSegmenterModuleImpl();
  // x: [n, 3, h, w] (ArmSegmenterInput, channels first; sides multiples of 8) ->
  // [n, 1, h / 2, w / 2] logits of "robot".
  torch::Tensor forward(const torch::Tensor& x);
  std::vector<NamedTensor> Export();

 private:
  std::vector<torch::nn::Conv2d> encoder_;
  torch::nn::Conv2d dec2_{nullptr}, dec1_{nullptr}, head_{nullptr};
};
TORCH_MODULE(ArmSegmenterModule);

// Logits [n, 1, h / 2, w / 2] resized bilinearly to [n, 1, h, w] (as the C++ segmenter does).
torch::Tensor UpsampleLogits(const torch::Tensor& logits, int64_t h, int64_t w);

}  // namespace vicx::train
