// The LibTorch V2T-ICON module against docs/v2t-icon-model.md: shapes, the attention mask and
// what it implies, RoPE, the fast path against the literal one, weights export, and agreement
// with the Eigen engine on the same weights.
#include "client/model/train/model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "core/base/safetensors.h"
#include "core/linalg/kernels.h"
#include "core/testing/test_tmp.h"
#include "core/testing/v2t_test_util.h"
#include "core/v2t/engine.h"

namespace vicx::train {
namespace {

// The shared tiny architecture with two reference blocks, three rounds and short windows, so
// that the literal full-sequence path and the masks are exercised at every depth.
v2t::Architecture TinyArch() {
  v2t::Architecture a = vicx::testing::TinyArch(12);
  a.ref_layers = 2;
  a.rounds = 3;
  a.window = 6;
  a.max_refs = 3;
  return a;
}

struct Inputs {
  torch::Tensor query, ref_image, ref_state, num_valid;
};

Inputs RandomInputs(int b, int t, int n, int d, int64_t seed) {
  torch::manual_seed(uint64_t(seed));
  Inputs in;
  in.query = torch::randn({b, t, d});
  in.ref_image = torch::randn({b, t, n, d});
  in.ref_state = torch::rand({b, t, n, 4}) * 2 - 1;
  in.num_valid = torch::randint(0, n + 1, {b, t}, torch::kLong);
  return in;
}

// A model whose LayerNorms and biases are not at their trivial initial values, so that a
// transposed or misnamed tensor cannot hide.
V2tIcon PerturbedModel(const v2t::Architecture& a, uint64_t seed) {
  torch::manual_seed(seed);
  V2tIcon m(a);
  torch::NoGradGuard no_grad;
  for (auto& p : m->parameters()) p.add_(torch::randn_like(p) * 0.1);
  return m;
}

torch::Tensor Eval(V2tIcon& m, const Inputs& in) {
  torch::NoGradGuard no_grad;
  return m->forward(in.query, in.ref_image, in.ref_state, in.num_valid);
}

double MaxDiff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

TEST(ModelTest, OutputShapes) {
  const v2t::Architecture a = TinyArch();
  V2tIcon m = PerturbedModel(a, 1);
  EXPECT_EQ(Eval(m, RandomInputs(2, 6, 3, 12, 2)).sizes(), (std::vector<int64_t>{2, 6, 4}));
  EXPECT_EQ(Eval(m, RandomInputs(1, 1, 3, 12, 3)).sizes(), (std::vector<int64_t>{1, 1, 4}));
  EXPECT_EQ(Eval(m, RandomInputs(3, 4, 0, 12, 4)).sizes(), (std::vector<int64_t>{3, 4, 4}));
  EXPECT_EQ(Eval(m, RandomInputs(2, 5, 5, 12, 5)).sizes(), (std::vector<int64_t>{2, 5, 4}));
}

TEST(ModelTest, MaskIsTheDocs) {
  // N = 3 slots, 2 valid: query reads {0, 1, 2}; refs read themselves and {1, 2}; nobody but
  // the query reads token 0; invalid slot 3 reads itself and the valid refs.
  const torch::Tensor mask = RefAttentionMask(torch::tensor({2}, torch::kLong), 3)[0];
  const int allowed[4][4] = {{1, 1, 1, 0}, {0, 1, 1, 0}, {0, 1, 1, 0}, {0, 1, 1, 1}};
  for (int i = 0; i < 4; ++i) {
    for (int m = 0; m < 4; ++m) {
      const float v = mask[i][m].item<float>();
      if (allowed[i][m]) {
        EXPECT_EQ(v, 0.f) << i << "," << m;
      } else {
        EXPECT_EQ(v, -std::numeric_limits<float>::infinity()) << i << "," << m;
      }
    }
  }
  const torch::Tensor none = RefAttentionMask(torch::tensor({0}, torch::kLong), 2)[0];
  EXPECT_EQ(none[0][0].item<float>(), 0.f);
  EXPECT_TRUE(std::isinf(none[0][1].item<float>()));
  EXPECT_TRUE(std::isinf(none[0][2].item<float>()));
}

TEST(ModelTest, FastPathMatchesTheLiteralDoc) {
  for (int rounds : {1, 3}) {
    v2t::Architecture a = TinyArch();
    a.rounds = rounds;
    V2tIcon m = PerturbedModel(a, 7);
    for (int n : {0, 1, 3}) {
      const Inputs in = RandomInputs(2, 6, n, 12, 10 + n);
      torch::NoGradGuard no_grad;
      const torch::Tensor fast = m->forward(in.query, in.ref_image, in.ref_state, in.num_valid);
      const torch::Tensor full =
          m->ForwardFullSequence(in.query, in.ref_image, in.ref_state, in.num_valid);
      EXPECT_LT(MaxDiff(fast, full), 1e-5) << "rounds " << rounds << " N " << n;
    }
  }
}

TEST(ModelTest, NoContextIgnoresEveryReferenceSlot) {
  V2tIcon m = PerturbedModel(TinyArch(), 3);
  Inputs in = RandomInputs(2, 6, 3, 12, 4);
  in.num_valid = torch::zeros({2, 6}, torch::kLong);
  const torch::Tensor base = Eval(m, in);
  Inputs changed = in;
  changed.ref_image = torch::randn({2, 6, 3, 12}) * 10;
  changed.ref_state = torch::full({2, 6, 3, 4}, std::numeric_limits<float>::quiet_NaN());
  EXPECT_TRUE(torch::equal(Eval(m, changed), base));
  // No slots at all is the same function as no valid slots.
  Inputs empty = in;
  empty.ref_image = torch::zeros({2, 6, 0, 12});
  empty.ref_state = torch::zeros({2, 6, 0, 4});
  EXPECT_LT(MaxDiff(Eval(m, empty), base), 1e-6);
}

TEST(ModelTest, InvalidSlotsNeverInfluenceTheOutput) {
  V2tIcon m = PerturbedModel(TinyArch(), 5);
  const Inputs in = RandomInputs(3, 6, 3, 12, 6);
  const torch::Tensor base = Eval(m, in);
  const torch::Tensor invalid =
      (torch::arange(3).view({1, 1, 3}) >= in.num_valid.unsqueeze(-1)).unsqueeze(-1);
  Inputs changed = in;
  changed.ref_image = torch::where(invalid, torch::randn_like(in.ref_image) * 5, in.ref_image);
  changed.ref_state = torch::where(invalid, torch::randn_like(in.ref_state), in.ref_state);
  EXPECT_TRUE(torch::equal(Eval(m, changed), base));
  // ... while a valid slot does matter.
  Inputs valid = in;
  valid.num_valid = torch::full({3, 6}, 3, torch::kLong);
  Inputs valid_changed = valid;
  valid_changed.ref_image = valid.ref_image.clone();
  valid_changed.ref_image.select(2, 0).add_(1.0);
  EXPECT_GT(MaxDiff(Eval(m, valid_changed), Eval(m, valid)), 1e-4);
}

TEST(ModelTest, ReferencesNeverSeeTheQuery) {
  V2tIcon m = PerturbedModel(TinyArch(), 8);
  const Inputs in = RandomInputs(2, 6, 3, 12, 9);
  Inputs other = in;
  other.query = torch::randn_like(in.query);
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> s1, s2;
  const torch::Tensor out1 =
      m->ForwardFullSequence(in.query, in.ref_image, in.ref_state, in.num_valid, &s1);
  const torch::Tensor out2 =
      m->ForwardFullSequence(other.query, other.ref_image, other.ref_state, other.num_valid, &s2);
  ASSERT_EQ(s1.size(), 3u);
  ASSERT_EQ(s2.size(), 3u);
  EXPECT_GT(MaxDiff(out1, out2), 1e-4);  // the query does matter to the output
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_TRUE(torch::equal(s1[k], s2[k])) << "round " << k;  // but not to the references
    EXPECT_TRUE(torch::equal(s1[k], s1[0])) << "round " << k;  // which are the same every round
  }
}

TEST(ModelTest, RopeDependsOnlyOnRelativePosition) {
  torch::manual_seed(11);
  const int hd = 8;
  const torch::Tensor q = torch::randn({hd}), k = torch::randn({hd});
  auto score = [&](int64_t pq, int64_t pk) {
    const torch::Tensor rq = ApplyRope(q.view({1, hd}), MakeRope({pq}, hd, 10000.0));
    const torch::Tensor rk = ApplyRope(k.view({1, hd}), MakeRope({pk}, hd, 10000.0));
    return (rq * rk).sum().item<double>();
  };
  EXPECT_NEAR(score(3, 1), score(7, 5), 1e-5);
  EXPECT_NEAR(score(0, 4), score(10, 14), 1e-5);
  EXPECT_GT(std::abs(score(3, 1) - score(3, 2)), 1e-4);
  // Position 0 is the identity, and the rotation is the engine's.
  EXPECT_TRUE(
      torch::allclose(ApplyRope(q.view({1, hd}), MakeRope({0}, hd, 10000.0)), q.view({1, hd})));
  std::vector<float> v(q.data_ptr<float>(), q.data_ptr<float>() + hd);
  v2t::RopeRotate(v.data(), hd, 5, 10000.0);
  const torch::Tensor mine = ApplyRope(q.view({1, hd}), MakeRope({5}, hd, 10000.0));
  for (int i = 0; i < hd; ++i) EXPECT_NEAR(mine[0][i].item<float>(), v[size_t(i)], 1e-6);
}

TEST(ModelTest, ExportedTensorsAreExactlyTheExpectedOnes) {
  const v2t::Architecture a = TinyArch();
  V2tIcon m = PerturbedModel(a, 12);
  std::set<std::pair<std::string, std::vector<int64_t>>> mine, expected;
  for (const NamedTensor& t : m->ToNamedTensors()) mine.insert({t.name, t.shape});
  for (const auto& e : v2t::ExpectedTensors(a)) expected.insert(e);
  EXPECT_EQ(mine, expected);
  int muon = 0;
  for (const auto& [name, shape] : expected) muon += IsMuonParameter(name);
  EXPECT_EQ(muon, 4 * (a.ref_layers + a.temp_layers) + 1);
}

TEST(ModelTest, SafetensorsRoundTrip) {
  const v2t::Architecture a = TinyArch();
  V2tIcon m = PerturbedModel(a, 13);
  const std::string path = vicx::testing::ScratchDir() + "/model.safetensors";
  ASSERT_TRUE(WriteSafetensors(path, m->ToNamedTensors(), {}).ok());
  auto read = ReadSafetensors(path);
  ASSERT_TRUE(read.ok()) << read.status();
  V2tIcon other = PerturbedModel(a, 14);
  const Inputs in = RandomInputs(2, 6, 3, 12, 15);
  EXPECT_GT(MaxDiff(Eval(other, in), Eval(m, in)), 1e-4);
  ASSERT_TRUE(other->LoadNamedTensors(*read).ok());
  EXPECT_TRUE(torch::equal(Eval(other, in), Eval(m, in)));

  std::vector<NamedTensor> bad = *read;
  bad.pop_back();
  absl::Status st = other->LoadNamedTensors(bad);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find(read->back().name), absl::string_view::npos) << st;
  bad = *read;
  bad[0].shape = {1, int64_t(bad[0].data.size())};
  st = other->LoadNamedTensors(bad);
  EXPECT_NE(st.message().find(bad[0].name), absl::string_view::npos) << st;
  bad = *read;
  bad.push_back({"extra.weight", {1}, {0.f}});
  st = other->LoadNamedTensors(bad);
  EXPECT_NE(st.message().find("extra.weight"), absl::string_view::npos) << st;
}

// The engine's output minus the LibTorch model's, worst case, on the same inputs.
double EngineVsTorch(const v2t::Engine& engine, V2tIcon& m, const Inputs& in) {
  const torch::Tensor mine = Eval(m, in);
  const int64_t batch = in.query.size(0), t_len = in.query.size(1), n = in.ref_image.size(2);
  std::vector<v2t::Window> windows(static_cast<size_t>(batch));
  for (int64_t b = 0; b < batch; ++b) {
    v2t::Window& w = windows[size_t(b)];
    w.frames = int(t_len);
    w.slots = int(n);
    const torch::Tensor q = in.query[b].contiguous(), ri = in.ref_image[b].contiguous(),
                        rs = in.ref_state[b].contiguous(), nv = in.num_valid[b].contiguous();
    w.query.assign(q.data_ptr<float>(), q.data_ptr<float>() + q.numel());
    w.ref_image.assign(ri.data_ptr<float>(), ri.data_ptr<float>() + ri.numel());
    w.ref_state.assign(rs.data_ptr<float>(), rs.data_ptr<float>() + rs.numel());
    for (int64_t t = 0; t < t_len; ++t) w.num_valid.push_back(int(nv[t].item<int64_t>()));
  }
  std::vector<std::vector<float>> out;
  const absl::Status st = engine.Forward(windows, &out);
  EXPECT_TRUE(st.ok()) << st;
  if (!st.ok()) return 1e30;
  double worst = 0;
  for (int64_t b = 0; b < batch; ++b) {
    const torch::Tensor flat = mine[b].reshape({-1}).contiguous();
    for (int64_t i = 0; i < flat.numel(); ++i) {
      worst = std::max(
          worst, std::abs(double(out[size_t(b)][size_t(i)]) - double(flat.data_ptr<float>()[i])));
    }
  }
  return worst;
}

// Every linear kernel the engine can run on this CPU (the packed ones and the Eigen fallback).
std::vector<linalg::KernelSet> AvailableKernels() {
  std::vector<linalg::KernelSet> ks;
  for (auto k : {linalg::KernelSet::kAvx512, linalg::KernelSet::kAvx2, linalg::KernelSet::kEigen}) {
    if (linalg::KernelSetAvailable(k)) ks.push_back(k);
  }
  return ks;
}

TEST(ModelTest, EigenEngineComputesTheSameFunction) {
  for (auto anchor : {v2t::DecoderAnchor::kNone, v2t::DecoderAnchor::kRefMean}) {
    v2t::Architecture a = TinyArch();
    a.heads = 4;  // head_dim 4
    a.decoder_anchor = anchor;
    V2tIcon m = PerturbedModel(a, 21);
    v2t::ModelMeta meta;
    meta.arch = a;
    meta.encoder_id = "test/v1[]{}";
    meta.layout = {2, 2, 2, 4};  // 2 x 2 x 2 + 4 = 12
    meta.bounds.lo = {-1, -1, -1, -1};
    meta.bounds.hi = {1, 1, 1, 1};
    auto engine = v2t::Engine::FromTensors(meta, m->ToNamedTensors());
    ASSERT_TRUE(engine.ok()) << engine.status();
    for (linalg::KernelSet k : AvailableKernels()) {
      linalg::SetKernelSet(k);
      for (int n : {0, 2, 3}) {
        EXPECT_LT(EngineVsTorch(**engine, m, RandomInputs(2, 6, n, 12, 30 + n)), 1e-4)
            << "N " << n << " anchor " << v2t::DecoderAnchorName(anchor) << " kernel "
            << linalg::ActiveKernelSet();
      }
    }
    linalg::SetKernelSet(linalg::KernelSet::kAuto);
  }
}

TEST(ModelTest, RefMeanAnchorAddsTheMeanOfValidReferenceStates) {
  v2t::Architecture a = TinyArch();
  V2tIcon plain = PerturbedModel(a, 9);
  a.decoder_anchor = v2t::DecoderAnchor::kRefMean;
  V2tIcon anchored = PerturbedModel(a, 9);  // the same weights
  Inputs in = RandomInputs(1, 6, 3, 12, 2);
  in.num_valid = torch::tensor({{0, 1, 2, 3, 3, 2}}, torch::kLong);
  in.ref_state[0][2][2].fill_(std::numeric_limits<float>::quiet_NaN());  // invalid slot
  const torch::Tensor diff = Eval(anchored, in) - Eval(plain, in);
  for (int t = 0; t < 6; ++t) {
    const int64_t nv = in.num_valid[0][t].item<int64_t>();
    for (int d = 0; d < 4; ++d) {
      double mean = 0;
      for (int64_t j = 0; j < nv; ++j) mean += in.ref_state[0][t][j][d].item<double>() / double(nv);
      EXPECT_NEAR(diff[0][t][d].item<double>(), mean, 1e-5) << "t " << t << " d " << d;
    }
  }
}

// The models we ship, at their real size, with all N = 5 references and with none (N = 0):
// the parity requirement on normalised outputs.
class ShippedModel : public ::testing::TestWithParam<std::string> {};

TEST_P(ShippedModel, MatchesTheEigenEngine) {
  const std::string dir = std::string(VICX_SOURCE_DIR) + "/models/" + GetParam();
  auto engine = v2t::Engine::Load(dir);
  ASSERT_TRUE(engine.ok()) << engine.status();
  const v2t::Architecture& a = (*engine)->meta().arch;
  auto weights = ReadSafetensors(dir + "/" + (*engine)->meta().weights_file);
  ASSERT_TRUE(weights.ok()) << weights.status();
  V2tIcon m(a);
  ASSERT_TRUE(m->LoadNamedTensors(*weights).ok());
  for (linalg::KernelSet k : AvailableKernels()) {
    linalg::SetKernelSet(k);
    for (int n : {a.max_refs, 0}) {
      Inputs in = RandomInputs(2, a.window, n, a.image_dim, 40 + n);
      in.query = in.query.abs();  // image vectors are coverages and a normalised feature
      in.ref_image = in.ref_image.abs();
      in.num_valid.fill_(n);
      EXPECT_LT(EngineVsTorch(**engine, m, in), 1e-4)
          << "N " << n << " kernel " << linalg::ActiveKernelSet();
    }
  }
  linalg::SetKernelSet(linalg::KernelSet::kAuto);
}

INSTANTIATE_TEST_SUITE_P(Models, ShippedModel,
                         ::testing::Values("v2t-icon-cpu", "v2t-icon-pose-cnn"),
                         [](const ::testing::TestParamInfo<std::string>& i) {
                           return i.param == "v2t-icon-cpu" ? std::string("Canonical")
                                                            : std::string("PoseCnn");
                         });

}  // namespace
}  // namespace vicx::train
