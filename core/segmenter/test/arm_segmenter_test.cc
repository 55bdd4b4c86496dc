// The C++ arm segmenter on weights written here: output shapes for frames of any size, the same
// answer every time, the bilinear resize's arithmetic, mask IoU, and malformed weights refused
// with the tensor named. Parity with LibTorch and trained weights are tested beside the trainer
// (client/model/train_segmenter/test).
#include "core/segmenter/arm_segmenter.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "core/base/file_util.h"
#include "core/base/rng.h"
#include "core/base/safetensors.h"
#include "core/testing/arm_segmenter_test_util.h"
#include "core/testing/test_tmp.h"

namespace vicx {
namespace {

std::vector<NamedTensor> RandomWeights(uint64_t seed) {
  return testing::ArmSegmenterRandomWeights(seed);
}

std::string Bytes(const std::vector<NamedTensor>& t) {
  auto b = EncodeSafetensors(t, {});
  EXPECT_TRUE(b.ok());
  return *b;
}

Image RandomRgb(int w, int h, uint64_t seed) {
  Image img(w, h, 3);
  Rng rng(seed);
  for (uint8_t& v : img.pixels) v = uint8_t(rng.NextU64() % 256);
  return img;
}

TEST(ArmSegmenter, MasksHaveTheFramesSizeAndAreDeterministic) {
  auto seg = ArmSegmenter::FromBytes(Bytes(RandomWeights(1)), "w");
  ASSERT_TRUE(seg.ok()) << seg.status();
  for (auto [w, h] : {std::pair{224, 224}, std::pair{131, 77}, std::pair{640, 480}}) {
    const Image frame = RandomRgb(w, h, 2);
    auto a = (*seg)->Mask(frame);
    auto b = (*seg)->Mask(frame);
    ASSERT_TRUE(a.ok() && b.ok()) << a.status();
    EXPECT_EQ(a->width, w);
    EXPECT_EQ(a->height, h);
    EXPECT_EQ(a->channels, 1);
    EXPECT_EQ(a->pixels, b->pixels);
  }
  auto logits = (*seg)->Logits(RandomRgb(64, 32, 3));
  ASSERT_TRUE(logits.ok());
  EXPECT_EQ(logits->size(), size_t(32 * 16));
  EXPECT_FALSE((*seg)->Logits(RandomRgb(60, 32, 3)).ok());  // not a multiple of 8
  EXPECT_FALSE((*seg)->Mask(Image(10, 10, 1)).ok());        // not RGB
  EXPECT_EQ((*seg)->sha256().size(), 64u);
}

TEST(ArmSegmenter, ResizeLogitsIsBilinearWithHalfPixelCentres) {
  // 2 x 1 -> 4 x 1: output centres 0.5, 1.5, 2.5, 3.5 map to -0.25 (clamped to 0), 0.25, 0.75,
  // 1.25 (clamped to the last sample).
  const std::vector<float> out = ResizeLogits({0.f, 4.f}, 1, 2, 1, 4);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_FLOAT_EQ(out[0], 0.f);
  EXPECT_FLOAT_EQ(out[1], 1.f);
  EXPECT_FLOAT_EQ(out[2], 3.f);
  EXPECT_FLOAT_EQ(out[3], 4.f);
}

TEST(ArmSegmenter, MaskIoU) {
  Image a(4, 1, 1), b(4, 1, 1);
  EXPECT_DOUBLE_EQ(MaskIoU(a, b), 1.0);  // both empty
  a.pixels = {255, 255, 0, 0};
  b.pixels = {255, 0, 255, 0};
  EXPECT_DOUBLE_EQ(MaskIoU(a, b), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(MaskIoU(a, Image(3, 1, 1)), -1.0);
}

TEST(ArmSegmenter, MalformedWeightsAreRefusedWithTheTensorNamed) {
  std::vector<NamedTensor> w = RandomWeights(1);
  auto expect_error = [](const std::vector<NamedTensor>& t, const std::string& needle) {
    auto seg = ArmSegmenter::FromBytes(Bytes(t), "seg.safetensors");
    ASSERT_FALSE(seg.ok());
    EXPECT_NE(seg.status().message().find(needle), std::string::npos) << seg.status();
    EXPECT_NE(seg.status().message().find("seg.safetensors"), std::string::npos);
  };
  std::vector<NamedTensor> missing(w.begin() + 1, w.end());
  expect_error(missing, "enc1.weight");
  std::vector<NamedTensor> shaped = w;
  for (NamedTensor& t : shaped) {
    if (t.name == "dec2.weight") {
      t.shape = {16, 63, 3, 3};
      t.data.resize(16 * 63 * 9);
    }
  }
  expect_error(shaped, "dec2.weight");
  std::vector<NamedTensor> nan = w;
  nan.back().data[0] = std::nanf("");
  expect_error(nan, nan.back().name);
  std::vector<NamedTensor> extra = w;
  extra.push_back({"spare", {1}, {0.f}});
  expect_error(extra, "spare");
  auto garbage = ArmSegmenter::FromBytes("not a safetensors file", "g.safetensors");
  EXPECT_FALSE(garbage.ok());
  EXPECT_FALSE(ArmSegmenter::Load("/nonexistent-dir").ok());
}

TEST(ArmSegmenter, TheCalibratedThresholdIsReadAndCheckedAgainstTheWeights) {
  const std::string dir =
      testing::WriteArmSegmenterRandomWeights(JoinPath(testing::ScratchDir(), "seg"), 2);
  auto seg = ArmSegmenter::Load(dir);
  ASSERT_TRUE(seg.ok()) << seg.status();
  EXPECT_EQ((*seg)->logit_threshold(), 0.0);  // no calibration.json
  const Image frame = RandomRgb(224, 224, 9);
  // The threshold decides: above every logit nothing is robot, below every one all is.
  ASSERT_TRUE(WriteArmSegmenterCalibration(dir, (*seg)->sha256(), {20, "test"}).ok());
  auto high = ArmSegmenter::Load(dir);
  ASSERT_TRUE(high.ok()) << high.status();
  EXPECT_EQ((*high)->logit_threshold(), 20.0);
  (*high)->set_logit_threshold(-20);
  auto all = (*high)->Mask(frame);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(std::count(all->pixels.begin(), all->pixels.end(), 255), 224 * 224);
  // A calibration of other weights is refused, naming the field.
  ASSERT_TRUE(WriteArmSegmenterCalibration(dir, std::string(64, 'a'), {1, "other"}).ok());
  auto other = ArmSegmenter::Load(dir);
  ASSERT_FALSE(other.ok());
  EXPECT_NE(other.status().message().find("weights_sha256"), std::string::npos) << other.status();
  EXPECT_FALSE(WriteArmSegmenterCalibration(dir, (*seg)->sha256(), {50, "x"}).ok());
  ASSERT_TRUE(WriteFileAtomic(JoinPath(dir, kArmSegmenterCalibrationFile), "{\"format\": 3}").ok());
  auto bad = ArmSegmenter::Load(dir);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("format"), std::string::npos) << bad.status();
}

}  // namespace
}  // namespace vicx
