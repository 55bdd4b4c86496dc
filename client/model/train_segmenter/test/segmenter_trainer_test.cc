// The arm segmenter end to end: the C++ segmenter computes what the LibTorch module computes; a
// short run on full-scene frames the simulator renders learns to find the arm in a frame of a
// seed it never saw (well above the untrained network, and above a bound it can miss); a run
// resumes to the same weights; test arms and changed definitions are refused.
#include <gtest/gtest.h>

#include <cmath>

#include "client/data/collect.h"
#include "client/model/train_segmenter/segment_data.h"
#include "client/model/train_segmenter/segmenter_module.h"
#include "client/model/train_segmenter/segmenter_trainer.h"
#include "core/base/file_util.h"
#include "core/base/safetensors.h"
#include "core/data/dataset.h"
#include "core/segmenter/arm_segmenter.h"
#include "core/testing/test_tmp.h"

namespace vicx::train {
namespace {

// Full-scene `reach` episodes, 96 x 96, with masks and RGB frames.
std::string Collect(const std::string& out, const std::string& arms, int episodes,
                    uint64_t seed_start) {
  CollectOptions o;
  o.out_dir = out;
  o.tasks = {{"reach", episodes}};
  o.embodiment = arms;
  o.seed_start = seed_start;
  o.width = o.height = 96;
  o.rgb = true;
  o.progress = false;
  auto sum = RunCollect(o);
  EXPECT_TRUE(sum.ok()) << sum.status();
  return out;
}

SegmenterTrainConfig SmallRun(const std::string& data, const std::string& out) {
  SegmenterTrainConfig c;
  c.data = {data};
  c.out = out;
  c.frame_stride = 4;
  c.batch = 8;
  c.crop = 64;
  c.steps = 150;
  c.lr = 1e-2;
  c.threads = 2;
  c.log_every = 1000;
  c.checkpoint_every = 50;
  return c;
}

// Mean IoU of `seg`'s masks over every 10th frame of the dataset's episodes.
double MeanIoU(const ArmSegmenter& seg, const std::string& dataset) {
  auto man = ReadManifest(dataset);
  EXPECT_TRUE(man.ok());
  double sum = 0;
  int n = 0;
  for (const EpisodeMeta& e : man->episodes) {
    auto ep = ReadEpisode(JoinPath(JoinPath(dataset, "episodes"), e.id));
    EXPECT_TRUE(ep.ok());
    for (int i = 0; i < e.num_frames; i += 10) {
      auto rgb = ReadPng(ep->RgbFramePath(i));
      auto truth = ReadPng(ep->MaskFramePath(i));
      EXPECT_TRUE(rgb.ok() && truth.ok());
      auto mask = seg.Mask(*rgb);
      EXPECT_TRUE(mask.ok()) << mask.status();
      sum += MaskIoU(*mask, *truth);
      ++n;
    }
  }
  return sum / n;
}

TEST(ArmSegmenterParity, CppSegmenterComputesWhatTheTorchModuleComputes) {
  torch::manual_seed(3);
  ArmSegmenterModule m;
  auto bytes = EncodeSafetensors(m->Export(), {});
  ASSERT_TRUE(bytes.ok());
  auto seg = ArmSegmenter::FromBytes(*bytes, "parity");
  ASSERT_TRUE(seg.ok()) << seg.status();
  Image rgb(48, 40, 3);
  Rng rng(5);
  for (uint8_t& v : rgb.pixels) v = uint8_t(rng.NextU64() % 256);
  auto logits = (*seg)->Logits(rgb);
  ASSERT_TRUE(logits.ok()) << logits.status();
  std::vector<float> x = ChannelsFirstInput(rgb);
  torch::NoGradGuard no_grad;
  const torch::Tensor t = m->forward(torch::from_blob(x.data(), {1, 3, 40, 48})).contiguous();
  ASSERT_EQ(t.numel(), int64_t(logits->size()));
  ASSERT_EQ(logits->size(), size_t(20 * 24));
  double worst = 0;
  for (int64_t i = 0; i < t.numel(); ++i)
    worst = std::max(worst, double(std::abs(t.data_ptr<float>()[i] - (*logits)[size_t(i)])));
  EXPECT_LT(worst, 1e-4);
  // The resize to the frame's size is torch's bilinear interpolation.
  const torch::Tensor up = UpsampleLogits(t, 40, 48).contiguous();
  const std::vector<float> mine = ResizeLogits(*logits, 20, 24, 40, 48);
  worst = 0;
  for (int64_t i = 0; i < up.numel(); ++i)
    worst = std::max(worst, double(std::abs(up.data_ptr<float>()[i] - mine[size_t(i)])));
  EXPECT_LT(worst, 1e-4);
}

TEST(ArmSegmenterTraining, ShortRunFindsTheArmInFramesOfUnseenSeeds) {
  const std::string root = vicx::testing::ScratchDir();
  const std::string data = Collect(JoinPath(root, "data"), "canonical,family:7", 2, 0);
  const std::string test = Collect(JoinPath(root, "test"), "canonical", 1, 50);
  SegmenterTrainConfig c = SmallRun(data, JoinPath(root, "run"));
  torch::manual_seed(c.seed);
  ArmSegmenterModule untrained;
  auto bytes = EncodeSafetensors(untrained->Export(), {});
  ASSERT_TRUE(bytes.ok());
  auto before = ArmSegmenter::FromBytes(*bytes, "untrained");
  ASSERT_TRUE(before.ok());
  auto sum = RunSegmenterTraining(c);
  ASSERT_TRUE(sum.ok()) << sum.status();
  EXPECT_TRUE(sum->complete);
  auto seg = ArmSegmenter::Load(c.out);
  ASSERT_TRUE(seg.ok()) << seg.status();
  EXPECT_TRUE(PathExists(JoinPath(c.out, kArmSegmenterJson)));
  const double iou_before = MeanIoU(**before, test), iou = MeanIoU(**seg, test);
  std::printf("IoU on an unseen seed: untrained %.3f, trained %.3f\n", iou_before, iou);
  EXPECT_GT(iou, iou_before + 0.3);
  EXPECT_GT(iou, 0.45);
}

TEST(ArmSegmenterTraining, ResumedRunEqualsUninterruptedRun) {
  const std::string root = vicx::testing::ScratchDir();
  const std::string data = Collect(JoinPath(root, "data"), "canonical", 1, 0);
  SegmenterTrainConfig c = SmallRun(data, JoinPath(root, "whole"));
  c.steps = 20;
  c.checkpoint_every = 10;
  ASSERT_TRUE(RunSegmenterTraining(c).ok());
  SegmenterTrainConfig r = c;
  r.out = JoinPath(root, "resumed");
  r.stop_after = 10;
  auto part = RunSegmenterTraining(r);
  ASSERT_TRUE(part.ok()) << part.status();
  EXPECT_FALSE(part->complete);
  r.stop_after = -1;
  ASSERT_TRUE(RunSegmenterTraining(r).ok());
  auto a = ReadFile(JoinPath(c.out, kArmSegmenterWeightsFile));
  auto b = ReadFile(JoinPath(r.out, kArmSegmenterWeightsFile));
  ASSERT_TRUE(a.ok() && b.ok());
  auto ta = DecodeSafetensors(*a, "a"), tb = DecodeSafetensors(*b, "b");
  ASSERT_TRUE(ta.ok() && tb.ok());
  ASSERT_EQ(ta->size(), tb->size());
  for (size_t i = 0; i < ta->size(); ++i) EXPECT_EQ((*ta)[i].data, (*tb)[i].data) << (*ta)[i].name;
  // The same directory with another definition is refused, naming the flag.
  r.lr = 5e-3;
  auto changed = RunSegmenterTraining(r);
  ASSERT_FALSE(changed.ok());
  EXPECT_NE(changed.status().message().find("--lr"), std::string::npos) << changed.status();
}

TEST(ArmSegmenterTraining, RefusesTestArmsAndDataWithoutRgb) {
  const std::string root = vicx::testing::ScratchDir();
  const std::string industrial = Collect(JoinPath(root, "industrial"), "industrial", 1, 0);
  auto st = RunSegmenterTraining(SmallRun(industrial, JoinPath(root, "a")));
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.status().message().find("industrial"), std::string::npos) << st.status();
  // Validation data must be of validation arms: training arms there are refused too.
  const std::string canon = Collect(JoinPath(root, "canon"), "canonical", 1, 0);
  SegmenterTrainConfig c = SmallRun(canon, JoinPath(root, "b"));
  c.val = {canon};
  st = RunSegmenterTraining(c);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.status().message().find("--val"), std::string::npos) << st.status();
  CollectOptions o;
  o.out_dir = JoinPath(root, "norgb");
  o.tasks = {{"reach", 1}};
  o.width = o.height = 64;
  o.progress = false;
  ASSERT_TRUE(RunCollect(o).ok());
  st = RunSegmenterTraining(SmallRun(o.out_dir, JoinPath(root, "c")));
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.status().message().find("--rgb"), std::string::npos) << st.status();
}

}  // namespace
}  // namespace vicx::train
