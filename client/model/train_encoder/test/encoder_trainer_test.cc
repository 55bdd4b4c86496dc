// The pose encoder end to end: the C++ encoder computes what the LibTorch module computes; a
// run on rollouts the simulator renders in two arms learns to redraw the second arm as the
// canonical one (closer than the untrained network, and retrieving across arms within a
// bound); a run resumes to the same weights; test arms and changed definitions are refused.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "client/data/collect.h"
#include "client/model/train_encoder/encoder_trainer.h"
#include "client/model/train_encoder/pair_data.h"
#include "client/model/train_encoder/pose_cnn_module.h"
#include "core/base/file_util.h"
#include "core/base/rng.h"
#include "core/data/dataset.h"
#include "core/encoders/pose_cnn.h"
#include "core/testing/test_tmp.h"

namespace vicx::train {
namespace {

// `reach` rollouts rendered in the given arms (exact cross-arm pairs), 96 x 96 with masks.
std::string Collect(const std::string& out, const std::string& arms, int episodes,
                    uint64_t seed_start) {
  CollectOptions o;
  o.out_dir = out;
  o.tasks = {{"reach", episodes}};
  o.embodiment = arms;
  o.seed_start = seed_start;
  o.width = o.height = 96;
  o.progress = false;
  auto sum = RunCollect(o);
  EXPECT_TRUE(sum.ok()) << sum.status();
  return out;
}

// The frames (global features and states) of one arm's episodes in a dataset.
struct ArmFrames {
  std::vector<std::vector<float>> features;
  std::vector<RobotState> states;
};
ArmFrames Encode(const ImageEncoder& enc, const std::string& dataset, const std::string& arm) {
  auto man = ReadManifest(dataset);
  EXPECT_TRUE(man.ok());
  ArmFrames out;
  for (const EpisodeMeta& e : man->episodes) {
    if (e.embodiment != arm) continue;
    auto ep = ReadEpisode(JoinPath(JoinPath(dataset, "episodes"), e.id));
    EXPECT_TRUE(ep.ok());
    for (int i = 0; i < int(ep->states.size()); ++i) {
      auto img = ReadModelFrame(*ep, i, true);
      EXPECT_TRUE(img.ok());
      ImageFeatures f;
      EXPECT_TRUE(enc.Encode(*img, &f).ok());
      out.features.push_back(f.global);
      out.states.push_back(ep->states[size_t(i)]);
    }
  }
  return out;
}

// Median hand distance (mm) from each query frame to the reference frame whose global
// feature is nearest.
double Top1Mm(const ArmFrames& queries, const ArmFrames& refs) {
  std::vector<double> err;
  for (size_t q = 0; q < queries.features.size(); ++q) {
    size_t best = 0;
    double best_dot = -2;
    for (size_t r = 0; r < refs.features.size(); ++r) {
      double dot = 0;
      for (size_t k = 0; k < refs.features[r].size(); ++k)
        dot += double(queries.features[q][k]) * refs.features[r][k];
      if (dot > best_dot) best_dot = dot, best = r;
    }
    err.push_back(1000 * HandDistance(queries.states[q], refs.states[best]));
  }
  std::nth_element(err.begin(), err.begin() + long(err.size() / 2), err.end());
  return err[err.size() / 2];
}

TEST(PoseCnnParity, TheCppEncoderComputesWhatTheLibTorchModuleDoes) {
  const std::string dir = testing::ScratchDir();
  torch::manual_seed(7);
  PoseCnnModule m;
  const std::string path = JoinPath(dir, "w.safetensors");
  ASSERT_TRUE(WriteSafetensors(path, m->Export(), {}).ok());
  auto enc = MakePoseCnnEncoder(path);
  ASSERT_TRUE(enc.ok()) << enc.status();
  Rng rng(3);
  for (int trial = 0; trial < 4; ++trial) {
    // Random blobs at an odd size: the resampling is the encoder's, the network is compared.
    Image mask(131, 97, 1);
    const double cx = rng.Uniform(20, 110), cy = rng.Uniform(20, 80), r = rng.Uniform(8, 30);
    for (int y = 0; y < mask.height; ++y)
      for (int x = 0; x < mask.width; ++x)
        if (std::hypot(x - cx, (y - cy) * 1.7) < r || rng.Uniform() < 0.05)
          mask.pixels[size_t(y) * mask.width + x] = 255;
    ImageFeatures f;
    ASSERT_TRUE((*enc)->Encode(mask, &f).ok());
    std::vector<float> in = PoseCnnInput(mask);
    torch::NoGradGuard no_grad;
    const torch::Tensor out = torch::sigmoid(m->forward(torch::from_blob(
                                                 in.data(), {1, 1, kPoseCnnInput, kPoseCnnInput})))
                                  .reshape({-1})
                                  .contiguous();
    ASSERT_EQ(out.numel(), kPoseCnnOutput * kPoseCnnOutput);
    const std::vector<float> coverage(out.data_ptr<float>(), out.data_ptr<float>() + out.numel());
    ImageFeatures want;
    PoseCnnFeatures(coverage, &want);
    ASSERT_EQ(want.global.size(), f.global.size());
    ASSERT_EQ(want.patches.size(), f.patches.size());
    double gmax = 0, pmax = 0;
    for (size_t i = 0; i < f.global.size(); ++i)
      gmax = std::max(gmax, double(std::abs(want.global[i] - f.global[i])));
    for (size_t i = 0; i < f.patches.size(); ++i)
      pmax = std::max(pmax, double(std::abs(want.patches[i] - f.patches[i])));
    // Centring the global feature of a near-uniform untrained output magnifies float rounding.
    EXPECT_LT(gmax, 1e-4) << trial;
    EXPECT_LT(pmax, 1e-5) << trial;
  }
}

// Median distance between the global feature of a frame in `arm` through `enc` and the
// silhouette encoder's feature of the canonical arm's frame at the same step: 0 when `enc`
// redraws that arm as the canonical one exactly.
double DistanceToCanonical(const ImageEncoder& enc, const std::string& dataset,
                           const std::string& arm) {
  auto man = ReadManifest(dataset);
  EXPECT_TRUE(man.ok());
  auto silhouette = MakeEncoder("silhouette");
  std::vector<double> d;
  for (const EpisodeMeta& e : man->episodes) {
    if (e.embodiment != "canonical") continue;
    auto canonical = ReadEpisode(JoinPath(JoinPath(dataset, "episodes"), e.id));
    auto other =
        ReadEpisode(JoinPath(JoinPath(dataset, "episodes"), EpisodeId(e.task, arm, e.seed)));
    EXPECT_TRUE(canonical.ok() && other.ok());
    for (int i = 0; i < int(canonical->states.size()); ++i) {
      ImageFeatures want, got;
      EXPECT_TRUE((*silhouette)->Encode(*ReadPng(canonical->ArmFramePath(i)), &want).ok());
      EXPECT_TRUE(enc.Encode(*ReadModelFrame(*other, i, true), &got).ok());
      double s2 = 0;
      for (size_t k = 0; k < want.global.size(); ++k)
        s2 += (double(want.global[k]) - got.global[k]) * (double(want.global[k]) - got.global[k]);
      d.push_back(std::sqrt(s2));
    }
  }
  std::nth_element(d.begin(), d.begin() + long(d.size() / 2), d.end());
  return d[d.size() / 2];
}

TEST(EncoderTrainer, LearnsToRedrawAnotherArmAsTheCanonicalOne) {
  const std::string dir = testing::ScratchDir();
  const std::string arms = "canonical,family:11";
  const std::string train = Collect(JoinPath(dir, "train"), arms, 6, 0);
  const std::string held = Collect(JoinPath(dir, "held"), arms, 2, 500);
  EncoderTrainConfig c;
  c.data = {train};
  c.out = JoinPath(dir, "run");
  c.frame_stride = 1;
  c.pairs = 16;
  c.steps = 200;
  c.threads = 1;
  c.log_every = 100;
  auto sum = RunEncoderTraining(c);
  ASSERT_TRUE(sum.ok()) << sum.status();
  ASSERT_TRUE(sum->complete);
  auto trained = MakePoseCnnEncoder(JoinPath(c.out, kEncoderWeightsFile));
  ASSERT_TRUE(trained.ok()) << trained.status();
  torch::manual_seed(c.seed);
  PoseCnnModule init;
  const std::string init_path = JoinPath(dir, "init.safetensors");
  ASSERT_TRUE(WriteSafetensors(init_path, init->Export(), {}).ok());
  auto untrained = MakePoseCnnEncoder(init_path);
  ASSERT_TRUE(untrained.ok());
  // Held-out rollouts: the second arm's frames should read as the canonical arm's silhouette
  // of the same step, and then retrieve that step among the canonical frames.
  const double before = DistanceToCanonical(**untrained, held, "family:11");
  const double after = DistanceToCanonical(**trained, held, "family:11");
  const double top1 =
      Top1Mm(Encode(**trained, held, "family:11"), Encode(**trained, held, "canonical"));
  std::printf(
      "feature distance to the canonical silhouette: untrained %.3f, trained %.3f; "
      "cross-arm top-1 median %.1f mm\n",
      before, after, top1);
  EXPECT_LT(after, 0.5 * before);
  EXPECT_LT(top1, 15.0);
  EXPECT_TRUE(PathExists(JoinPath(c.out, kEncoderJson)));
}

TEST(EncoderTrainer, AnInterruptedRunResumesToTheSameWeights) {
  const std::string dir = testing::ScratchDir();
  const std::string data = Collect(JoinPath(dir, "data"), "canonical,family:12", 2, 0);
  EncoderTrainConfig c;
  c.data = {data};
  c.pairs = 8;
  c.steps = 12;
  c.threads = 1;
  c.checkpoint_every = 5;
  c.out = JoinPath(dir, "straight");
  ASSERT_TRUE(RunEncoderTraining(c).ok());
  c.out = JoinPath(dir, "resumed");
  c.stop_after = 7;
  auto part = RunEncoderTraining(c);
  ASSERT_TRUE(part.ok()) << part.status();
  EXPECT_FALSE(part->complete);
  c.stop_after = -1;
  auto rest = RunEncoderTraining(c);
  ASSERT_TRUE(rest.ok()) << rest.status();
  EXPECT_TRUE(rest->complete);
  auto a = ReadFile(JoinPath(JoinPath(dir, "straight"), kEncoderWeightsFile));
  auto b = ReadFile(JoinPath(c.out, kEncoderWeightsFile));
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(*a == *b) << "resumed weights differ from the uninterrupted run's";
  c.lr = 1e-4;
  auto changed = RunEncoderTraining(c);
  ASSERT_FALSE(changed.ok());
  EXPECT_NE(changed.status().message().find("--lr"), std::string::npos) << changed.status();
}

TEST(EncoderTrainer, RefusesArmsKeptForSelectionOrTest) {
  const std::string dir = testing::ScratchDir();
  for (const std::string arms : {"canonical,industrial", "canonical,family:1000001"}) {
    const std::string data = Collect(JoinPath(dir, arms.substr(10)), arms, 1, 0);
    auto loaded = LoadPairData({data}, 1, 1);
    ASSERT_FALSE(loaded.ok()) << arms;
    EXPECT_NE(loaded.status().message().find(arms.substr(10)), std::string::npos)
        << loaded.status();
  }
}

}  // namespace
}  // namespace vicx::train
