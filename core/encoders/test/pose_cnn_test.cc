// The pose encoder's C++ inference: output shapes and normalisation, determinism, that a mask
// and an arm-only frame of the same pixels read alike, its id covering the weights, finding
// weights on the search path by sha256, and refusing malformed weights with the tensor named.
// Parity with LibTorch is tested beside the trainer (client/model/train_encoder/test).
#include "core/encoders/pose_cnn.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <functional>

#include "core/base/file_util.h"
#include "core/base/safetensors.h"
#include "core/testing/pose_cnn_test_util.h"
#include "core/testing/test_tmp.h"

namespace vicx {
namespace {

std::vector<NamedTensor> RandomWeights(uint64_t seed) {
  return testing::PoseCnnRandomWeights(seed);
}

std::string WriteWeights(const std::string& path, const std::vector<NamedTensor>& t) {
  EXPECT_TRUE(WriteSafetensors(path, t, {{"format", kPoseCnnFormat}}).ok());
  return path;
}

// A 1-channel mask with a thick slanted bar: something arm-like at any size.
Image BarMask(int w, int h, double slope) {
  Image m(w, h, 1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double d =
          std::abs((y - h * 0.8) - slope * (x - w * 0.3)) / std::sqrt(1 + slope * slope);
      m.pixels[size_t(y) * w + x] = d < w * 0.06 ? 255 : 0;
    }
  }
  return m;
}

class PoseCnnTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::ScratchDir(); }
  std::string dir_;
};

TEST_F(PoseCnnTest, EncodesToTheDocumentedShapesNormalisedAndDeterministic) {
  auto enc = MakePoseCnnEncoder(WriteWeights(JoinPath(dir_, "w.safetensors"), RandomWeights(1)));
  ASSERT_TRUE(enc.ok()) << enc.status();
  EXPECT_TRUE((*enc)->reads_mask());
  ImageFeatures a, b;
  ASSERT_TRUE((*enc)->Encode(BarMask(224, 224, -0.8), &a).ok());
  ASSERT_TRUE((*enc)->Encode(BarMask(224, 224, -0.8), &b).ok());
  ASSERT_EQ(a.global.size(), size_t(kPoseCnnGrid * kPoseCnnGrid));
  ASSERT_EQ(a.patches.size(), size_t(kPoseCnnGrid * kPoseCnnGrid * 4));
  EXPECT_EQ(a.grid_h, kPoseCnnGrid);
  EXPECT_EQ(a.patch_dim, 4);
  double norm = 0;
  for (float v : a.global) norm += double(v) * v;
  EXPECT_NEAR(norm, 1.0, 1e-5);
  EXPECT_EQ(a.global, b.global);
  EXPECT_EQ(a.patches, b.patches);
  // Another pose gives another feature.
  ImageFeatures c;
  ASSERT_TRUE((*enc)->Encode(BarMask(224, 224, 0.5), &c).ok());
  double dot = 0;
  for (size_t i = 0; i < a.global.size(); ++i) dot += double(a.global[i]) * c.global[i];
  EXPECT_LT(dot, 0.9999);
}

TEST_F(PoseCnnTest, AMaskAndAnArmOnlyFrameOfTheSamePixelsReadAlike) {
  auto enc = MakePoseCnnEncoder(WriteWeights(JoinPath(dir_, "w.safetensors"), RandomWeights(2)));
  ASSERT_TRUE(enc.ok());
  const Image mask = BarMask(160, 120, -0.5);
  Image rgb(160, 120, 3);
  for (size_t i = 0; i < mask.pixels.size(); ++i)
    if (mask.pixels[i]) rgb.pixels[3 * i] = 200, rgb.pixels[3 * i + 2] = 90;
  ImageFeatures m, r;
  ASSERT_TRUE((*enc)->Encode(mask, &m).ok());
  ASSERT_TRUE((*enc)->Encode(rgb, &r).ok());
  EXPECT_EQ(m.global, r.global);
  EXPECT_EQ(PoseCnnInput(mask).size(), size_t(kPoseCnnInput * kPoseCnnInput));
}

// The network is trained to output the canonical arm's silhouette coverage; features made from
// that coverage are the silhouette encoder's own, so a perfect network on the canonical arm
// would be the silhouette.
TEST_F(PoseCnnTest, FeaturesOfTheTargetCoverageAreTheSilhouettes) {
  Image frame(224, 224, 3);
  const Image bar = BarMask(224, 224, -0.7);
  for (size_t i = 0; i < bar.pixels.size(); ++i)
    if (bar.pixels[i]) frame.pixels[3 * i] = 180;
  ImageFeatures want, got;
  ASSERT_TRUE((*MakeEncoder("silhouette"))->Encode(frame, &want).ok());
  PoseCnnFeatures(PoseCnnTarget(frame), &got);
  ASSERT_EQ(got.global.size(), want.global.size());
  ASSERT_EQ(got.patches.size(), want.patches.size());
  for (size_t i = 0; i < want.global.size(); ++i) EXPECT_NEAR(got.global[i], want.global[i], 1e-5);
  for (size_t i = 0; i < want.patches.size(); ++i)
    EXPECT_NEAR(got.patches[i], want.patches[i], 1e-6);
}

TEST_F(PoseCnnTest, ItsIdIsItsWeights) {
  auto a = MakePoseCnnEncoder(WriteWeights(JoinPath(dir_, "a.safetensors"), RandomWeights(1)));
  auto a2 = MakePoseCnnEncoder(WriteWeights(JoinPath(dir_, "a2.safetensors"), RandomWeights(1)));
  auto b = MakePoseCnnEncoder(WriteWeights(JoinPath(dir_, "b.safetensors"), RandomWeights(2)));
  ASSERT_TRUE(a.ok() && a2.ok() && b.ok());
  EXPECT_EQ((*a)->id().name, kPoseCnnName);
  EXPECT_EQ((*a)->id().fitted_sha256.size(), 64u);
  EXPECT_EQ((*a)->id(), (*a2)->id());
  EXPECT_NE((*a)->id().ToString(), (*b)->id().ToString());
}

TEST_F(PoseCnnTest, ARecordedIdFindsItsWeightsOnTheSearchPathAndNoOthers) {
  const std::string root = JoinPath(dir_, "encoders");
  ASSERT_TRUE(MakeDirs(JoinPath(root, kPoseCnnName)).ok());
  const std::string file =
      WriteWeights(JoinPath(JoinPath(root, kPoseCnnName), "encoder.safetensors"), RandomWeights(3));
  auto direct = MakeEncoder(std::string(kPoseCnnName) + ":" + file);
  ASSERT_TRUE(direct.ok()) << direct.status();
  const std::string id = (*direct)->id().ToString();
  ::setenv("VICX_ENCODER_PATH", root.c_str(), 1);
  auto found = MakeEncoderFor(id);
  ASSERT_TRUE(found.ok()) << found.status();
  EXPECT_EQ((*found)->id().ToString(), id);
  auto by_name = MakeEncoder(kPoseCnnName);
  ASSERT_TRUE(by_name.ok()) << by_name.status();
  // Other weights under the same name are not the recorded encoder.
  WriteWeights(file, RandomWeights(4));
  auto stale = MakeEncoderFor(id);
  ASSERT_FALSE(stale.ok());
  EXPECT_EQ(stale.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(stale.status().message().find("other weights"), std::string::npos) << stale.status();
  ::unsetenv("VICX_ENCODER_PATH");
}

// The weights in models/ load, are what their record says, and are found by name from the
// repository root (the search path's default "models").
TEST_F(PoseCnnTest, TheShippedEncoderLoadsAndMatchesItsRecord) {
  const std::string dir = JoinPath(JoinPath(VICX_SOURCE_DIR, "models"), kPoseCnnName);
  auto enc = MakePoseCnnEncoder(JoinPath(dir, "encoder.safetensors"));
  ASSERT_TRUE(enc.ok()) << enc.status();
  auto record = ReadFile(JoinPath(dir, "encoder.json"));
  ASSERT_TRUE(record.ok());
  EXPECT_NE(record->find("\"weights_sha256\": \"" + (*enc)->id().fitted_sha256 + "\""),
            std::string::npos);
  ::setenv("VICX_ENCODER_PATH", JoinPath(VICX_SOURCE_DIR, "models").c_str(), 1);
  auto by_id = MakeEncoderFor((*enc)->id().ToString());
  ::unsetenv("VICX_ENCODER_PATH");
  ASSERT_TRUE(by_id.ok()) << by_id.status();
}

TEST_F(PoseCnnTest, MalformedWeightsAreRefusedNamingTheTensor) {
  struct Case {
    const char* what;
    std::function<void(std::vector<NamedTensor>*)> edit;
    const char* expect;
  };
  const std::vector<Case> cases = {
      {"missing", [](auto* t) { t->erase(t->begin()); }, "is missing"},
      {"shape",
       [](auto* t) {
         for (auto& n : *t)
           if (n.name == "conv2.weight") n.shape = {32, 16, 9}, n.data.resize(32 * 16 * 9);
       },
       "'conv2.weight' has shape [32, 16, 9]"},
      {"extra",
       [](auto* t) {
         t->push_back({"spare.weight", {2}, {1, 2}});
       },
       "spare.weight"},
      {"nan",
       [](auto* t) {
         for (auto& n : *t)
           if (n.name == "conv3.bias") n.data[3] = std::nanf("");
       },
       "'conv3.bias' is not finite"},
  };
  for (const Case& c : cases) {
    std::vector<NamedTensor> t = RandomWeights(5);
    c.edit(&t);
    const std::string path = WriteWeights(JoinPath(dir_, std::string(c.what) + ".safetensors"), t);
    auto enc = MakePoseCnnEncoder(path);
    ASSERT_FALSE(enc.ok()) << c.what;
    EXPECT_NE(enc.status().message().find(c.expect), std::string::npos) << enc.status();
    EXPECT_NE(enc.status().message().find(path), std::string::npos) << enc.status();
  }
  ASSERT_TRUE(WriteFileAtomic(JoinPath(dir_, "junk"), "not a weights file").ok());
  EXPECT_FALSE(MakePoseCnnEncoder(JoinPath(dir_, "junk")).ok());
  EXPECT_FALSE(MakePoseCnnEncoder(JoinPath(dir_, "absent")).ok());
}

}  // namespace
}  // namespace vicx
