#include "client/model/train_encoder/pose_cnn_module.h"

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

std::vector<NamedTensor> PoseCnnModuleImpl::Export() {
  std::vector<NamedTensor> out;
  for (const auto& p : named_parameters()) {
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
