#include "client/model/train_segmenter/segmenter_module.h"

#include "client/model/train/module_checkpoint.h"
#include "core/segmenter/arm_segmenter.h"

namespace vicx::train {
namespace {

namespace F = torch::nn::functional;

torch::Tensor Up2(const torch::Tensor& x) {
  return F::interpolate(x, F::InterpolateFuncOptions()
                               .scale_factor(std::vector<double>{2.0, 2.0})
                               .mode(torch::kNearest));
}

}  // namespace

ArmSegmenterModuleImpl::ArmSegmenterModuleImpl() {
  auto conv = [&](const ArmSegmenterConv& c) {
    return register_module(c.name, torch::nn::Conv2d(torch::nn::Conv2dOptions(c.in, c.out, c.kernel)
                                                         .stride(c.stride)
                                                         .padding(c.kernel / 2)));
  };
  for (const ArmSegmenterConv& c : kArmSegmenterEncoder) encoder_.push_back(conv(c));
  dec2_ = conv(kArmSegmenterDec2);
  dec1_ = conv(kArmSegmenterDec1);
  head_ = conv(kArmSegmenterHead);
}

torch::Tensor ArmSegmenterModuleImpl::forward(const torch::Tensor& x) {
  const torch::Tensor e1 = torch::relu(encoder_[0]->forward(x));
  const torch::Tensor e2 = torch::relu(encoder_[1]->forward(e1));
  const torch::Tensor e3 = torch::relu(encoder_[2]->forward(e2));
  const torch::Tensor e4 = torch::relu(encoder_[3]->forward(e3));
  const torch::Tensor d2 = torch::relu(dec2_->forward(torch::cat({Up2(e4), e2}, 1)));
  const torch::Tensor d1 = torch::relu(dec1_->forward(torch::cat({Up2(d2), e1}, 1)));
  return head_->forward(d1);
}

std::vector<NamedTensor> ArmSegmenterModuleImpl::Export() { return ModuleTensors(*this); }

torch::Tensor UpsampleLogits(const torch::Tensor& logits, int64_t h, int64_t w) {
  return F::interpolate(logits, F::InterpolateFuncOptions()
                                    .size(std::vector<int64_t>{h, w})
                                    .mode(torch::kBilinear)
                                    .align_corners(false));
}

}  // namespace vicx::train
