#include "client/model/train_encoder/pose_cnn_module.h"

#include "client/model/train/module_checkpoint.h"
#include "core/encoders/pose_cnn.h"

namespace vicx::train {

PoseCnnModuleImpl::PoseCnnModuleImpl() {
  auto conv = [&](const PoseCnnConv& c) {
    return register_module(c.name, torch::nn::Conv2d(torch::nn::Conv2dOptions(c.in, c.out, c.kernel)
                                                         .stride(c.stride)
                                                         .padding(c.kernel / 2)));
  };
  for (const PoseCnnConv& c : kPoseCnnDown) down_.push_back(conv(c));
  up_ = conv(kPoseCnnUp);
  head_ = conv(kPoseCnnHead);
}

torch::Tensor PoseCnnModuleImpl::forward(const torch::Tensor& x) {
  torch::Tensor h = x;
  for (auto& c : down_) h = torch::relu(c->forward(h));
  namespace F = torch::nn::functional;
  h = F::interpolate(h, F::InterpolateFuncOptions()
                            .scale_factor(std::vector<double>{2.0, 2.0})
                            .mode(torch::kNearest));
  return head_->forward(torch::relu(up_->forward(h)));
}

std::vector<NamedTensor> PoseCnnModuleImpl::Export() { return ModuleTensors(*this); }

}  // namespace vicx::train
