// The translation path on a small store and a tiny random model on disk: windows, blending,
// retrieval, the kNN baseline, filters and option validation.
#include "core/translator/translator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <set>

#include "core/base/file_util.h"
#include "core/base/safetensors.h"
#include "core/base/sha256.h"
#include "core/calibration/rerank.h"
#include "core/encoders/encoder.h"
#include "core/testing/test_tmp.h"
#include "core/testing/v2t_test_util.h"
#include "core/v2t/model.h"

namespace vicx {
namespace {

using testing::RandomTensors;
using testing::TinyArch;
using testing::WriteModelDir;

constexpr int kEpisodes = 6;
constexpr int kFramesPerEpisode = 30;

std::vector<float> RandomUnit(std::mt19937& rng, int dim) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<float> v(static_cast<size_t>(dim));
  double norm = 0;
  for (float& x : v) {
    x = u(rng);
    norm += double(x) * x;
  }
  for (float& x : v) x /= float(std::sqrt(norm));
  return v;
}

bool Contains(const absl::Status& st, const std::string& needle) {
  return std::string(st.message()).find(needle) != std::string::npos;
}

// Features as a video the translator reads (no frames: no gripper head).
EncodedVideo Encoded(std::vector<ImageFeatures> features) {
  EncodedVideo v;
  v.features = std::move(features);
  return v;
}

// Retrieve's answer into `out`.
bool Got(absl::StatusOr<std::vector<std::vector<Hit>>> hits, std::vector<std::vector<Hit>>* out) {
  if (!hits.ok()) return false;
  *out = *std::move(hits);
  return true;
}

// A calibration holding `gate`, calibrated on `store`.
calib::Calibration Gated(const calib::ContextGate& gate, const ReferenceStore& store) {
  calib::Calibration c;
  c.gate = gate;
  calib::SetCalibratedStore(store, &c);
  return c;
}

// A store of kEpisodes episodes ("ep0".. ; tasks alternate reach / drawer-open) in two shards,
// random features in the silhouette layout, and a tiny random model trained "on" it.
class TranslatorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = testing::ScratchDir();
    auto enc = MakeEncoder("silhouette");
    ASSERT_TRUE(enc.ok()) << enc.status();
    encoder_id_ = (*enc)->id().ToString();
    grid_h_ = (*enc)->grid_h();
    grid_w_ = (*enc)->grid_w();
    cell_dim_ = (*enc)->patch_dim();
    dim_ = (*enc)->global_dim();
    patch_dim_ = grid_h_ * grid_w_ * cell_dim_;
    ASSERT_EQ(patch_dim_ + dim_, 1280);

    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    for (int e = 0; e < kEpisodes; ++e) {
      episodes_.push_back({"ep" + std::to_string(e), e % 2 ? "drawer-open" : "reach", "canonical"});
    }
    shards_.resize(2);
    for (int e = 0; e < kEpisodes; ++e) {
      ShardData& d = shards_[size_t(e < kEpisodes / 2 ? 0 : 1)];
      d.dim = dim_;
      d.patch_dim = patch_dim_;
      for (int f = 0; f < kFramesPerEpisode; ++f) {
        const std::vector<float> g = RandomUnit(rng, dim_);
        d.features.insert(d.features.end(), g.begin(), g.end());
        for (int i = 0; i < patch_dim_; ++i) d.patches.push_back(u(rng));
        d.states.insert(d.states.end(), {-0.3f + 0.6f * u(rng), 0.4f + 0.4f * u(rng),
                                         0.05f + 0.25f * u(rng), u(rng)});
        d.episode.push_back(uint32_t(e));
        d.frame.push_back(uint32_t(f));
      }
    }
    store_dir_ = JoinPath(root_, "store");
    ASSERT_TRUE(WriteStore(store_dir_, encoder_id_, episodes_, shards_, {}).ok());
    auto store = ReferenceStore::Open(store_dir_);
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = std::move(*store);
    ASSERT_EQ(store_->image_dim(), 1280);

    model_dir_ = JoinPath(root_, "model");
    ASSERT_TRUE(WriteModelDir(model_dir_, Meta(), RandomTensors(TinyArch(1280), 3)).ok());
    auto engine = v2t::Engine::Load(model_dir_, encoder_id_);
    ASSERT_TRUE(engine.ok()) << engine.status();
    engine_ = std::move(*engine);
    auto tr = Translator::Create(store_.get(), engine_.get());
    ASSERT_TRUE(tr.ok()) << tr.status();
    tr_ = std::move(*tr);
  }

  v2t::ModelMeta Meta() const {
    v2t::ModelMeta m;
    m.arch = TinyArch(patch_dim_ + dim_);
    m.encoder_id = encoder_id_;
    m.layout = {grid_h_, grid_w_, cell_dim_, dim_};
    m.bounds = store_->bounds();
    m.training_json = R"({"preset":"test"})";
    m.git_revision = "test";
    m.weights_sha256 = std::string(64, '0');
    return m;
  }

  // Random frames in the store's layout.
  std::vector<ImageFeatures> RandomFrames(int n, uint32_t seed) const {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<ImageFeatures> out(static_cast<size_t>(n));
    for (ImageFeatures& f : out) {
      f.grid_h = grid_h_;
      f.grid_w = grid_w_;
      f.patch_dim = cell_dim_;
      f.patches.resize(size_t(patch_dim_));
      for (float& v : f.patches) v = u(rng);
      f.global = RandomUnit(rng, dim_);
    }
    return out;
  }

  // The stored frames of episode `e` as query features.
  std::vector<ImageFeatures> EpisodeFrames(int e) const {
    const ShardData& d = shards_[size_t(e < kEpisodes / 2 ? 0 : 1)];
    std::vector<ImageFeatures> out;
    for (size_t r = 0; r < d.size(); ++r) {
      if (d.episode[r] != uint32_t(e)) continue;
      ImageFeatures f;
      f.grid_h = grid_h_;
      f.grid_w = grid_w_;
      f.patch_dim = cell_dim_;
      f.patches.assign(d.patches.begin() + ptrdiff_t(r) * patch_dim_,
                       d.patches.begin() + ptrdiff_t(r + 1) * patch_dim_);
      f.global.assign(d.features.begin() + ptrdiff_t(r) * dim_,
                      d.features.begin() + ptrdiff_t(r + 1) * dim_);
      out.push_back(std::move(f));
    }
    return out;
  }

  // What the translator should compute, from the engine directly: the video's windows, each
  // frame's references taken from `refs` (the first `slots` of them), blended and denormalised.
  std::vector<RobotState> Expected(const std::vector<ImageFeatures>& frames, int slots, int overlap,
                                   const std::vector<std::vector<Hit>>& refs) const {
    const v2t::ModelMeta& m = engine_->meta();
    const int n = int(frames.size()), d = m.arch.image_dim;
    const auto spans = v2t::WindowSpans(n, m.arch.window, overlap);
    std::vector<v2t::Window> batch;
    for (const auto& [start, len] : spans) {
      v2t::Window w;
      w.frames = len;
      w.slots = slots;
      w.num_valid.assign(size_t(len), 0);
      w.ref_image.assign(size_t(len) * slots * d, 0.f);
      w.ref_state.assign(size_t(len) * slots * kStateDim, 0.f);
      for (int t = 0; t < len; ++t) {
        const std::vector<float> v = ImageVector(frames[size_t(start + t)]);
        w.query.insert(w.query.end(), v.begin(), v.end());
        if (slots == 0) continue;
        const auto& hits = refs[size_t(start + t)];
        w.num_valid[size_t(t)] = std::min<int>(slots, int(hits.size()));
        for (int j = 0; j < w.num_valid[size_t(t)]; ++j) {
          const size_t slot = size_t(t) * slots + size_t(j);
          store_->image_vector(hits[size_t(j)], &w.ref_image[slot * d]);
          const auto s = v2t::NormalizeState(m.bounds, store_->state(hits[size_t(j)]));
          std::copy(s.begin(), s.end(), w.ref_state.begin() + ptrdiff_t(slot) * kStateDim);
        }
      }
      batch.push_back(std::move(w));
    }
    std::vector<std::vector<float>> outputs;
    EXPECT_TRUE(engine_->Forward(batch, &outputs).ok());
    const std::vector<float> blended = v2t::BlendWindows(n, spans, outputs);
    std::vector<RobotState> out(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      std::array<float, kStateDim> s;
      for (int k = 0; k < kStateDim; ++k) s[size_t(k)] = blended[size_t(i) * kStateDim + k];
      out[size_t(i)] = v2t::DenormalizeState(m.bounds, s);
    }
    return out;
  }

  static void ExpectStatesNear(const std::vector<RobotState>& got,
                               const std::vector<RobotState>& want, float tol = 1e-5f) {
    ASSERT_EQ(got.size(), want.size());
    for (size_t i = 0; i < got.size(); ++i) {
      for (int k = 0; k < kStateDim; ++k) {
        EXPECT_NEAR(got[i][k], want[i][k], tol * (1 + std::fabs(want[i][k])))
            << "frame " << i << " dim " << k;
      }
    }
  }

  // What the gate tests translate episode 2's stored frames with: 5 references each, the
  // episode itself left out.
  static TranslateOptions GateTestOptions() {
    TranslateOptions o;
    o.num_refs = 5;
    o.keep_refs = true;
    o.filter.exclude_episodes = {"ep2"};
    return o;
  }

  // Translates `frames` with `gate` and checks that each frame's state is knn + w (network - knn)
  // with w = weight(i), `plain` being the ungated translation; the ramp must reach frames wholly
  // handed to their references, frames wholly the network's, and frames between. Returns the
  // gated translator.
  std::unique_ptr<Translator> ExpectGateBlends(const std::vector<ImageFeatures>& frames,
                                               const TranslateOptions& o, const Translation& plain,
                                               const calib::ContextGate& gate,
                                               const std::function<double(size_t)>& weight) {
    auto gated_tr = Translator::Create(store_.get(), engine_.get(), Gated(gate, *store_));
    EXPECT_TRUE(gated_tr.ok()) << gated_tr.status();
    if (!gated_tr.ok()) return nullptr;
    auto gated = (*gated_tr)->Translate(Encoded(frames), o);
    EXPECT_TRUE(gated.ok()) << gated.status();
    if (!gated.ok()) return nullptr;
    const std::vector<RobotState> knn = tr_->KnnStates(plain.refs);
    int none = 0, full = 0, between = 0;
    for (size_t i = 0; i < frames.size(); ++i) {
      const double w = weight(i);
      none += w == 0.0;
      full += w == 1.0;
      between += w > 0.0 && w < 1.0;
      for (int k = 0; k < kStateDim; ++k) {
        const float net = plain.states[i][k];
        EXPECT_NEAR(gated->states[i][k], knn[i][k] + float(w) * (net - knn[i][k]), 1e-5f)
            << "frame " << i << " dim " << k << " w " << w;
      }
    }
    EXPECT_GT(none, 0);
    EXPECT_GT(full, 0);
    EXPECT_GT(between, 0);
    return std::move(*gated_tr);
  }

  std::string root_, store_dir_, model_dir_, encoder_id_;
  int grid_h_ = 0, grid_w_ = 0, cell_dim_ = 0, dim_ = 0, patch_dim_ = 0;
  std::vector<StoreEpisode> episodes_;
  std::vector<ShardData> shards_;
  std::unique_ptr<ReferenceStore> store_;
  std::unique_ptr<v2t::Engine> engine_;
  std::unique_ptr<Translator> tr_;
};

TEST_F(TranslatorTest, CreateRefusesAModelOfAnotherEncoder) {
  v2t::ModelMeta m = Meta();
  m.encoder_id = "silhouette/v0[old]{}";
  auto engine = v2t::Engine::FromTensors(m, RandomTensors(m.arch, 3));
  ASSERT_TRUE(engine.ok()) << engine.status();
  auto tr = Translator::Create(store_.get(), engine->get());
  ASSERT_FALSE(tr.ok());
  EXPECT_EQ(tr.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(Contains(tr.status(), "silhouette/v0[old]{}")) << tr.status();
  EXPECT_TRUE(Contains(tr.status(), encoder_id_)) << tr.status();
  EXPECT_EQ(tr_->encoder().id().ToString(), encoder_id_);
}

TEST_F(TranslatorTest, TrainingTasksMissingFromTheStoreAreNamed) {
  v2t::ModelMeta m = Meta();
  EXPECT_TRUE(TrainingTasksMissingFromStore(*store_, m).empty()) << "no tasks in the summary";
  m.training_json = R"({"tasks":["drawer-open","reach"]})";
  EXPECT_TRUE(TrainingTasksMissingFromStore(*store_, m).empty());
  m.training_json = R"({"tasks":["reach","workspace-sweep","basketball"]})";
  EXPECT_EQ(TrainingTasksMissingFromStore(*store_, m),
            (std::vector<std::string>{"workspace-sweep", "basketball"}));
  m.training_json = R"({"tasks":"reach"})";  // not a list: nothing to compare
  EXPECT_TRUE(TrainingTasksMissingFromStore(*store_, m).empty());
  // A store lacking them is still served (with a warning).
  m.training_json = R"({"tasks":["workspace-sweep"]})";
  auto engine = v2t::Engine::FromTensors(m, RandomTensors(m.arch, 3));
  ASSERT_TRUE(engine.ok()) << engine.status();
  EXPECT_TRUE(Translator::Create(store_.get(), engine->get()).ok());
}

TEST_F(TranslatorTest, CreateRefusesAModelOfAnotherImageLayout) {
  v2t::ModelMeta m = Meta();
  m.arch.image_dim = 1280 - 1;
  m.layout.global_dim = dim_ - 1;
  auto engine = v2t::Engine::FromTensors(m, RandomTensors(m.arch, 3));
  ASSERT_TRUE(engine.ok()) << engine.status();
  auto tr = Translator::Create(store_.get(), engine->get());
  ASSERT_FALSE(tr.ok());
  EXPECT_EQ(tr.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(Contains(tr.status(), "1279")) << tr.status();
  EXPECT_TRUE(Contains(tr.status(), "1280")) << tr.status();
}

TEST_F(TranslatorTest, OneStatePerFrameForShortAndLongVideos) {
  const StateBounds& b = engine_->meta().bounds;
  for (int n : {1, 7, 25, 26, 60}) {
    const auto frames = RandomFrames(n, uint32_t(100 + n));
    for (int refs : {0, 5}) {
      TranslateOptions o;
      o.num_refs = refs;
      auto t = tr_->Translate(Encoded(frames), o);
      ASSERT_TRUE(t.ok()) << t.status();
      ASSERT_EQ(t->states.size(), size_t(n)) << "n " << n;
      EXPECT_TRUE(t->refs.empty());  // not asked for
      for (int i = 0; i < n; ++i) {
        // Denormalised: back in normalised units the random model's outputs are moderate.
        const auto s = v2t::NormalizeState(b, t->states[size_t(i)]);
        for (int k = 0; k < kStateDim; ++k) {
          ASSERT_TRUE(std::isfinite(t->states[size_t(i)][k]));
          EXPECT_LT(std::fabs(s[size_t(k)]), 10.f) << "n " << n << " frame " << i;
        }
      }
    }
  }
}

TEST_F(TranslatorTest, NoReferencesIsTheEngineWithoutContext) {
  for (int n : {1, 25, 26, 60}) {
    for (int overlap : {0, 5, 12}) {
      const auto frames = RandomFrames(n, uint32_t(7 * n + overlap));
      TranslateOptions o;
      o.num_refs = 0;
      o.overlap = overlap;
      auto t = tr_->Translate(Encoded(frames), o);
      ASSERT_TRUE(t.ok()) << t.status();
      SCOPED_TRACE(::testing::Message() << "n " << n << " overlap " << overlap);
      ExpectStatesNear(t->states, Expected(frames, 0, overlap, {}));
    }
  }
  // The overlap matters once there are several windows.
  const auto frames = RandomFrames(60, 1);
  TranslateOptions a, b;
  a.num_refs = b.num_refs = 0;
  a.overlap = 0;
  b.overlap = 12;
  EXPECT_NE(tr_->Translate(Encoded(frames), a)->states[30],
            tr_->Translate(Encoded(frames), b)->states[30]);
}

TEST_F(TranslatorTest, TheModelReadsTheKeptReferencesAndKnnIsTheirMean) {
  const auto frames = RandomFrames(40, 5);
  TranslateOptions o;
  o.num_refs = 3;
  o.keep_refs = true;
  auto t = tr_->Translate(Encoded(frames), o);
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_EQ(t->refs.size(), frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    ASSERT_EQ(t->refs[i].size(), 3u);
    // The hits are the store's own top 3 for this frame.
    std::vector<std::vector<Hit>> want;
    ASSERT_TRUE(store_->Search(frames[i].global.data(), 1, 3, {}, &want, 1).ok());
    for (int j = 0; j < 3; ++j) {
      EXPECT_EQ(t->refs[i][size_t(j)].shard, want[0][size_t(j)].shard);
      EXPECT_EQ(t->refs[i][size_t(j)].row, want[0][size_t(j)].row);
    }
    // The kNN baseline is their mean state.
    RobotState mean{};
    for (const Hit& h : t->refs[i]) {
      for (int k = 0; k < kStateDim; ++k) mean[k] += store_->state(h)[k] / 3.f;
    }
    const RobotState knn = tr_->KnnStates(t->refs)[i];
    for (int k = 0; k < kStateDim; ++k) EXPECT_NEAR(knn[k], mean[k], 1e-6f);
  }
  ExpectStatesNear(t->states, Expected(frames, 3, o.overlap, t->refs));
  // The references change the output.
  TranslateOptions none;
  none.num_refs = 0;
  EXPECT_NE(tr_->Translate(Encoded(frames), none)->states[0], t->states[0]);
  // N = 0 with keep_refs still retrieves (max_refs of them) but runs without context.
  none.keep_refs = true;
  auto z = tr_->Translate(Encoded(frames), none);
  ASSERT_TRUE(z.ok()) << z.status();
  ASSERT_EQ(z->refs.size(), frames.size());
  EXPECT_EQ(z->refs[0].size(), 5u);
  ExpectStatesNear(z->states, Expected(frames, 0, none.overlap, {}));
}

TEST(ModelRefs, AreTheFirstNumRefsHits) {
  const std::vector<Hit> hits = {{0, 1, 0.5f}, {1, 2, 1.0f}, {0, 3, 0.75f}};
  EXPECT_EQ(ModelRefs(hits, 2).size(), 2u);
  EXPECT_EQ(ModelRefs(hits, 2)[1].row, 2u);
  EXPECT_EQ(ModelRefs(hits, 0).size(), 0u);
  EXPECT_EQ(ModelRefs(hits, 9).size(), 3u);
}

TEST(MeanState, IsTheMeanOfEachDimension) {
  EXPECT_EQ(MeanState({}), (RobotState{0, 0, 0, 0}));
  const std::vector<RobotState> s = {{0, 1, 2, 1}, {0.5f, 0, 1, 0}};
  EXPECT_EQ(MeanState(s), (RobotState{0.25f, 0.5f, 1.5f, 0.5f}));
}

TEST_F(TranslatorTest, ContextGateMovesFramesTowardTheirReferencesBySimilarity) {
  const auto frames = EpisodeFrames(2);  // stored frames: similarities up to 1
  TranslateOptions o = GateTestOptions();
  auto plain = tr_->Translate(Encoded(frames), o);
  ASSERT_TRUE(plain.ok()) << plain.status();
  std::vector<double> sim;
  for (const auto& fh : plain->refs) sim.push_back(calib::MeanSimilarity(fh));
  std::vector<double> sorted = sim;
  std::sort(sorted.begin(), sorted.end());
  // A gate whose ramp puts a quarter of the frames below it and a quarter above it.
  const calib::ContextGate gate = {true, sorted[sorted.size() / 4], sorted[3 * sorted.size() / 4],
                                   "test"};
  ASSERT_LT(gate.zero_similarity, gate.full_similarity);
  const std::unique_ptr<Translator> gated_tr =
      ExpectGateBlends(frames, o, *plain, gate, [&](size_t i) {
        return std::clamp(
            (sim[i] - gate.zero_similarity) / (gate.full_similarity - gate.zero_similarity), 0.0,
            1.0);
      });
  ASSERT_NE(gated_tr, nullptr);
  // Without the gate, and with N = 0 (no references read, even when retrieved), the network's
  // output is what comes back.
  o.context_gate = false;
  auto off = gated_tr->Translate(Encoded(frames), o);
  ASSERT_TRUE(off.ok()) << off.status();
  ExpectStatesNear(off->states, plain->states);
  TranslateOptions zero = o;
  zero.num_refs = 0;
  zero.context_gate = true;
  auto z = gated_tr->Translate(Encoded(frames), zero);
  ASSERT_TRUE(z.ok()) << z.status();
  ASSERT_FALSE(z->refs.empty());
  ExpectStatesNear(z->states, Expected(frames, 0, zero.overlap, {}));
}

TEST_F(TranslatorTest, ContextGateHandsANetworkFarFromItsReferencesToThem) {
  const auto frames = EpisodeFrames(2);
  TranslateOptions o = GateTestOptions();
  auto plain = tr_->Translate(Encoded(frames), o);
  ASSERT_TRUE(plain.ok()) << plain.status();
  const std::vector<RobotState> knn = tr_->KnnStates(plain->refs);
  std::vector<double> dist;
  for (size_t i = 0; i < frames.size(); ++i) dist.push_back(HandDistance(plain->states[i], knn[i]));
  std::vector<double> sorted = dist;
  std::sort(sorted.begin(), sorted.end());
  ASSERT_GT(sorted.front(), 0.0);
  // Every frame's references trusted by similarity; the distances' ramp puts a quarter of the
  // frames before it and a quarter beyond it.
  calib::ContextGate gate = {true, -1.0, -0.5, "test"};
  gate.full_distance_m = sorted[sorted.size() / 4];
  gate.zero_distance_m = sorted[3 * sorted.size() / 4];
  ASSERT_LT(gate.full_distance_m, gate.zero_distance_m);
  EXPECT_NE(ExpectGateBlends(frames, o, *plain, gate,
                             [&](size_t i) {
                               return std::clamp((gate.zero_distance_m - dist[i]) /
                                                     (gate.zero_distance_m - gate.full_distance_m),
                                                 0.0, 1.0);
                             }),
            nullptr);
}

// Stored frames find themselves (mean similarity of 5 about 0.3); random frames do not (about
// 0.15). A gate handing frames wholly to their references up to 0.25 re-ranks only the random
// ones, by the overlap less the spill weight times the spill.
class ContextGateReRanking : public TranslatorTest, public ::testing::WithParamInterface<double> {};

TEST_P(ContextGateReRanking, ReRanksOnlyTheFramesItDoesNotTrust) {
  const double spill_weight = GetParam();
  std::vector<ImageFeatures> frames = EpisodeFrames(2);
  frames.resize(10);
  const auto strangers = RandomFrames(10, 21);
  frames.insert(frames.end(), strangers.begin(), strangers.end());
  auto tr = Translator::Create(store_.get(), engine_.get(),
                               Gated({true, 0.25, 0.5, "test", 20, spill_weight}, *store_));
  ASSERT_TRUE(tr.ok()) << tr.status();
  TranslateOptions o;
  std::vector<std::vector<Hit>> hits;
  ASSERT_TRUE(Got((*tr)->Retrieve(frames, 5, o), &hits));
  ASSERT_EQ(hits.size(), frames.size());
  int reranked = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    std::vector<std::vector<Hit>> near;
    ASSERT_TRUE(store_->Search(frames[i].global.data(), 1, 20, {}, &near, 1).ok());
    std::vector<Hit> want(near[0].begin(), near[0].begin() + 5);
    if (calib::MeanSimilarity(want) <= 0.25) {
      ++reranked;
      std::vector<float> v(size_t(store_->image_dim()));
      std::vector<std::pair<double, Hit>> by_overlap;
      for (const Hit& h : near[0]) {
        store_->image_vector(h, v.data());
        v.resize(size_t(patch_dim_));
        by_overlap.push_back(
            {calib::CoverageOverlap(frames[i].patches, v) -
                 spill_weight * calib::CoverageSpill(frames[i].patches, v, grid_h_, grid_w_),
             h});
        v.resize(size_t(store_->image_dim()));
      }
      std::stable_sort(by_overlap.begin(), by_overlap.end(),
                       [](const auto& a, const auto& b) { return a.first > b.first; });
      for (int j = 0; j < 5; ++j) want[size_t(j)] = by_overlap[size_t(j)].second;
    }
    ASSERT_EQ(hits[i].size(), 5u);
    for (int j = 0; j < 5; ++j) {
      EXPECT_EQ(hits[i][size_t(j)].shard, want[size_t(j)].shard) << "frame " << i << " ref " << j;
      EXPECT_EQ(hits[i][size_t(j)].row, want[size_t(j)].row) << "frame " << i << " ref " << j;
    }
  }
  EXPECT_EQ(reranked, 10);  // the strangers, and only they
  // The references the translation reads and averages are those.
  o.keep_refs = true;
  auto t = (*tr)->Translate(Encoded(frames), o);
  ASSERT_TRUE(t.ok()) << t.status();
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(t->refs[i].size(), 5u);
    EXPECT_EQ((*tr)->KnnStates(t->refs)[i], (*tr)->KnnStates({hits[i]})[0]);
  }
  // Without the gate (the network alone), every frame keeps its nearest.
  o.context_gate = false;
  ASSERT_TRUE(Got((*tr)->Retrieve(frames, 5, o), &hits));
  for (size_t i = 0; i < frames.size(); ++i) {
    std::vector<std::vector<Hit>> near;
    ASSERT_TRUE(store_->Search(frames[i].global.data(), 1, 5, {}, &near, 1).ok());
    for (int j = 0; j < 5; ++j) EXPECT_EQ(hits[i][size_t(j)].row, near[0][size_t(j)].row);
  }
}

INSTANTIATE_TEST_SUITE_P(SpillWeights, ContextGateReRanking, ::testing::Values(0.0, 0.5));

TEST_F(TranslatorTest, TheSpillWeightChangesWhichReferencesStrangersGet) {
  const auto strangers = RandomFrames(10, 21);
  std::vector<std::vector<Hit>> by_weight[2];
  for (int w = 0; w < 2; ++w) {
    auto tr = Translator::Create(store_.get(), engine_.get(),
                                 Gated({true, 0.25, 0.5, "test", 20, w == 0 ? 0.0 : 1.0}, *store_));
    ASSERT_TRUE(tr.ok()) << tr.status();
    ASSERT_TRUE(Got((*tr)->Retrieve(strangers, 5, {}), &by_weight[w]));
  }
  int changed = 0;
  for (size_t i = 0; i < strangers.size(); ++i) {
    for (size_t j = 0; j < 5; ++j) {
      const Hit &a = by_weight[0][i][j], &b = by_weight[1][i][j];
      changed += a.shard != b.shard || a.row != b.row;
    }
  }
  EXPECT_GT(changed, 0);  // else the weight is not read
}

// Frame i's top-5 of its 20 nearest ordered by `score` (stable: ties keep cosine order).
template <typename F>
std::vector<Hit> ReRanked(const ReferenceStore& store, const ImageFeatures& f, F score) {
  std::vector<std::vector<Hit>> near;
  EXPECT_TRUE(store.Search(f.global.data(), 1, 20, {}, &near, 1).ok());
  std::vector<std::pair<double, Hit>> ranked;
  for (const Hit& h : near[0]) ranked.push_back({score(h), h});
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<Hit> top;
  for (int j = 0; j < 5; ++j) top.push_back(ranked[size_t(j)].second);
  return top;
}

void ExpectSameHits(const std::vector<Hit>& got, const std::vector<Hit>& want, size_t frame) {
  ASSERT_EQ(got.size(), want.size()) << "frame " << frame;
  for (size_t j = 0; j < got.size(); ++j) {
    EXPECT_EQ(got[j].shard, want[j].shard) << "frame " << frame << " ref " << j;
    EXPECT_EQ(got[j].row, want[j].row) << "frame " << frame << " ref " << j;
  }
}

// The fixture's store again with a random 40 x 30 arm mask per entry, and a gate re-ranking on
// arm masks grown by 2 cells.
class ArmMaskReRanking : public TranslatorTest {
 protected:
  static constexpr int kW = 40, kH = 30;
  void SetUp() override {
    TranslatorTest::SetUp();
    std::vector<ShardData> shards = shards_;
    for (ShardData& d : shards) {
      d.mask_width = kW;
      d.mask_height = kH;
      for (size_t r = 0; r < d.size(); ++r) {
        const ArmMask m = RandomMask();
        d.masks.insert(d.masks.end(), m.bits.begin(), m.bits.end());
      }
    }
    const std::string dir = JoinPath(root_, "store-masks");
    ASSERT_TRUE(WriteStore(dir, encoder_id_, episodes_, shards, {}).ok());
    auto store = ReferenceStore::Open(dir);
    ASSERT_TRUE(store.ok()) << store.status();
    mask_store_ = std::move(*store);
    mask_gate_ = {true, 0.25, 0.5, "test", 20, 0.5, 2};
  }
  ArmMask RandomMask() {
    ArmMask m;
    m.width = kW;
    m.height = kH;
    m.bits.assign(ArmMaskWords(kW, kH), 0);
    for (int y = 0; y < kH; ++y) {
      for (int x = 0; x < kW; ++x) {
        if (rng_() % 3 == 0) m.bits[size_t(y)] |= uint64_t{1} << x;  // one word a row
      }
    }
    return m;
  }
  std::mt19937 rng_{5};
  std::unique_ptr<ReferenceStore> mask_store_;
  calib::ContextGate mask_gate_;
};

TEST_F(ArmMaskReRanking, StrangersAreReRankedOnTheStoresMasks) {
  auto tr = Translator::Create(mask_store_.get(), engine_.get(), Gated(mask_gate_, *mask_store_));
  ASSERT_TRUE(tr.ok()) << tr.status();
  EXPECT_TRUE((*tr)->uses_masks());
  std::vector<ImageFeatures> strangers = RandomFrames(8, 21);
  for (ImageFeatures& f : strangers) f.arm_mask = RandomMask();
  // A frame without a mask (features encoded elsewhere) is re-ranked on its patch grid.
  strangers[7].arm_mask = {};
  std::vector<std::vector<Hit>> hits;
  ASSERT_TRUE(Got((*tr)->Retrieve(strangers, 5, {}), &hits));
  int differ = 0;
  for (size_t i = 0; i < strangers.size(); ++i) {
    const ImageFeatures& f = strangers[i];
    ArmMaskScorer scorer(f.arm_mask, 2);
    std::vector<float> v(static_cast<size_t>(patch_dim_));
    auto on_masks = [&](const Hit& h) {
      return scorer.Overlap(mask_store_->mask(h)) - 0.5 * scorer.Spill(mask_store_->mask(h));
    };
    auto on_patches = [&](const Hit& h) {
      mask_store_->patches(h, v.data());
      return calib::CoverageOverlap(f.patches, v) -
             0.5 * calib::CoverageSpill(f.patches, v, grid_h_, grid_w_);
    };
    const std::vector<Hit> want =
        i < 7 ? ReRanked(*mask_store_, f, on_masks) : ReRanked(*mask_store_, f, on_patches);
    ExpectSameHits(hits[i], want, i);
    const std::vector<Hit> other =
        i < 7 ? ReRanked(*mask_store_, f, on_patches) : ReRanked(*mask_store_, f, on_masks);
    for (size_t j = 0; j < 5; ++j) differ += other[j].row != want[j].row;
  }
  EXPECT_GT(differ, 0);  // else this test could not tell masks from patches
  // Over a store without masks the same model re-ranks on the patch grids (and warns).
  auto bare = Translator::Create(store_.get(), engine_.get(), Gated(mask_gate_, *store_));
  ASSERT_TRUE(bare.ok()) << bare.status();
  EXPECT_FALSE((*bare)->uses_masks());
  ASSERT_TRUE(Got((*bare)->Retrieve(strangers, 5, {}), &hits));
  std::vector<float> v(static_cast<size_t>(patch_dim_));
  for (size_t i = 0; i < strangers.size(); ++i) {
    const ImageFeatures& f = strangers[i];
    ExpectSameHits(hits[i],
                   ReRanked(*store_, f,
                            [&](const Hit& h) {
                              store_->patches(h, v.data());
                              return calib::CoverageOverlap(f.patches, v) -
                                     0.5 * calib::CoverageSpill(f.patches, v, grid_h_, grid_w_);
                            }),
                   i);
  }
}

TEST_F(ArmMaskReRanking, EncodeAddsMasksOnTheStoresGridOnlyWhenTheyAreRead) {
  Image img(80, 60, 3);
  for (int y = 10; y < 30; ++y) {
    for (int x = 20; x < 60; ++x) img.row(y)[3 * x] = 200;
  }
  auto tr = Translator::Create(mask_store_.get(), engine_.get(), Gated(mask_gate_, *mask_store_));
  ASSERT_TRUE(tr.ok()) << tr.status();
  auto video = (*tr)->Encode({img, img});
  ASSERT_TRUE(video.ok()) << video.status();
  const ArmMask want = *MakeArmMask(img, kW, kH);
  for (const ImageFeatures& f : video->features) {
    EXPECT_EQ(f.arm_mask.width, kW);
    EXPECT_EQ(f.arm_mask.height, kH);
    EXPECT_EQ(f.arm_mask.bits, want.bits);
  }
  // A model that re-ranks on the patch grids, or a store without masks: none made.
  auto plain = Translator::Create(mask_store_.get(), engine_.get());
  ASSERT_TRUE(plain.ok());
  EXPECT_FALSE((*plain)->uses_masks());
  EXPECT_TRUE((*plain)->Encode({img})->features[0].arm_mask.empty());
  auto bare = Translator::Create(store_.get(), engine_.get(), Gated(mask_gate_, *store_));
  ASSERT_TRUE(bare.ok());
  EXPECT_TRUE((*bare)->Encode({img})->features[0].arm_mask.empty());
}

TEST_F(TranslatorTest, FilterIsHonoured) {
  const auto frames = EpisodeFrames(1);
  ASSERT_EQ(frames.size(), size_t(kFramesPerEpisode));
  TranslateOptions o;
  o.keep_refs = true;
  auto t = tr_->Translate(Encoded(frames), o);
  ASSERT_TRUE(t.ok()) << t.status();
  // Unfiltered, a stored frame finds itself first.
  for (const auto& hits : t->refs) EXPECT_EQ(store_->episode(hits[0]).id, "ep1");
  o.filter.exclude_episodes = {"ep1"};
  auto left_out = tr_->Translate(Encoded(frames), o);
  ASSERT_TRUE(left_out.ok()) << left_out.status();
  ASSERT_EQ(left_out->refs.size(), frames.size());
  for (const auto& hits : left_out->refs) {
    EXPECT_EQ(hits.size(), 5u);
    for (const Hit& h : hits) EXPECT_NE(store_->episode(h).id, "ep1");
  }
  ExpectStatesNear(left_out->states, Expected(frames, 5, o.overlap, left_out->refs));
  o.filter = {};
  o.filter.tasks = {"reach"};
  auto reach_only = tr_->Translate(Encoded(frames), o);
  ASSERT_TRUE(reach_only.ok());
  for (const auto& hits : reach_only->refs) {
    for (const Hit& h : hits) EXPECT_EQ(store_->episode(h).task, "reach");
  }
  // A filter that leaves nothing: no references, the kNN state is zero, the model still runs.
  o.filter.tasks = {"no-such-task"};
  auto nothing = tr_->Translate(Encoded(frames), o);
  ASSERT_TRUE(nothing.ok()) << nothing.status();
  for (const auto& hits : nothing->refs) EXPECT_TRUE(hits.empty());
  ExpectStatesNear(nothing->states, Expected(frames, 5, o.overlap, nothing->refs));
}

TEST_F(TranslatorTest, RejectsBadOptionsAndInputs) {
  const auto frames = RandomFrames(10, 2);
  TranslateOptions o;
  o.num_refs = 6;  // max_refs is 5
  auto st = tr_->Translate(Encoded(frames), o).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(st, "num_refs")) << st;
  o.num_refs = -1;
  st = tr_->Translate(Encoded(frames), o).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(st, "num_refs")) << st;
  o = {};
  o.overlap = 25;  // the window
  st = tr_->Translate(Encoded(frames), o).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(st, "overlap")) << st;
  o.overlap = -1;
  EXPECT_TRUE(Contains(tr_->Translate(Encoded(frames), o).status(), "overlap"));
  o = {};
  st = tr_->Translate(Encoded({}), o).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(st, "frames")) << st;
  st = tr_->Translate(std::vector<Image>{}, o).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(st, "frames")) << st;
  auto bad = frames;
  bad[3].global.pop_back();
  st = tr_->Translate(Encoded(bad), o).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(st, "frames[3]")) << st;
  bad = frames;
  bad[7].patches.resize(bad[7].patches.size() + 4);
  st = tr_->Translate(Encoded(bad), o).status();
  EXPECT_TRUE(Contains(st, "frames[7]")) << st;
  // An image the encoder refuses is named by its index.
  std::vector<Image> images(3, Image(64, 64, 3));
  images[1] = Image(2, 2, 3);
  st = tr_->Translate(images, o).status();
  EXPECT_FALSE(st.ok());
  EXPECT_TRUE(Contains(st, "frames[1]")) << st;
}

// A bar moving across 64 x 64 arm-only frames.
std::vector<Image> MovingBar(int n) {
  std::vector<Image> images;
  for (int i = 0; i < n; ++i) {
    Image img(64, 64, 3);
    const int x0 = 8 + i % 40, y0 = 10 + (i / 2) % 20;
    for (int y = y0; y < y0 + 20; ++y) {
      for (int x = x0; x < x0 + 8; ++x) std::fill_n(img.row(y) + 3 * x, 3, uint8_t(255));
    }
    images.push_back(std::move(img));
  }
  return images;
}

TEST_F(TranslatorTest, TranslatingImagesIsTranslatingTheirFeatures) {
  const std::vector<Image> images = MovingBar(30);
  TranslateOptions o;
  o.num_refs = 4;
  o.keep_refs = true;
  auto t = tr_->Translate(images, o);
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_EQ(t->states.size(), images.size());
  EXPECT_GE(t->timings.encode_ms, 0.0);
  EXPECT_GE(t->timings.model_ms, 0.0);
  std::vector<ImageFeatures> feats(images.size());
  for (size_t i = 0; i < images.size(); ++i) {
    ASSERT_TRUE(tr_->encoder().Encode(images[i], &feats[i]).ok());
  }
  auto f = tr_->Translate(Encoded(feats), o);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(t->states, f->states);
  EXPECT_EQ(tr_->KnnStates(t->refs), tr_->KnnStates(f->refs));
  ASSERT_EQ(t->refs.size(), f->refs.size());
  for (size_t i = 0; i < t->refs.size(); ++i) {
    ASSERT_EQ(t->refs[i].size(), f->refs[i].size());
    for (size_t j = 0; j < t->refs[i].size(); ++j) {
      EXPECT_EQ(t->refs[i][j].shard, f->refs[i][j].shard);
      EXPECT_EQ(t->refs[i][j].row, f->refs[i][j].row);
    }
  }
  // Different arm poses give different states.
  EXPECT_NE(t->states.front(), t->states.back());
}

TEST_F(TranslatorTest, EncodingOnSeveralThreadsGivesTheSameFeaturesAndNamesTheFirstBadFrame) {
  const std::vector<Image> images = MovingBar(11);
  auto one = tr_->Encode(images, 0, 1);
  ASSERT_TRUE(one.ok()) << one.status();
  for (int threads : {2, 3, 11, 64}) {
    auto many = tr_->Encode(images, 0, threads);
    ASSERT_TRUE(many.ok()) << many.status();
    ASSERT_EQ(many->features.size(), one->features.size());
    for (size_t i = 0; i < images.size(); ++i) {
      EXPECT_EQ(many->features[i].global, one->features[i].global) << threads << " threads";
      EXPECT_EQ(many->features[i].patches, one->features[i].patches) << threads << " threads";
    }
  }
  // Two bad frames in different runs: the earlier is named, as on one thread.
  std::vector<Image> bad = images;
  bad[4] = Image(2, 2, 3);
  bad[9] = Image(2, 2, 3);
  for (int threads : {1, 3}) {
    const absl::Status st = tr_->Encode(bad, 20, threads).status();
    EXPECT_FALSE(st.ok());
    EXPECT_TRUE(Contains(st, "frames[24]")) << threads << " threads: " << st;
  }
  TranslateOptions o;
  o.encode_threads = 2;
  auto t = tr_->Translate(images, o);
  ASSERT_TRUE(t.ok()) << t.status();
  auto t1 = tr_->Translate(images, TranslateOptions{});
  ASSERT_TRUE(t1.ok()) << t1.status();
  EXPECT_EQ(t->states, t1->states);
}

// A video streamed in pieces of every size gives Translate's states, the gate and the gripper
// head included, each state once and in order.
TEST_F(TranslatorTest, AStreamGivesTheWholeVideosStates) {
  calib::Calibration c = Gated({true, 0.1, 0.3, "test", 20, 0.5}, *store_);
  c.gripper.enabled = true;
  c.gripper.image_width = c.gripper.image_height = 64;
  // The hand's x, y in metres onto pixels: a head that finds the bar wherever it is.
  c.gripper.camera = {100, 0, 0, 32, 0, 100, 0, -28, 0, 0, 0, 1};
  c.gripper.search_half_width = 32;
  c.gripper.search_below = 64;
  c.gripper.crop_width = c.gripper.crop_height = 4;
  c.gripper.weights.assign(16, 0.05f);
  c.gripper.bias = 0.1;
  auto tr = Translator::Create(store_.get(), engine_.get(), c);
  ASSERT_TRUE(tr.ok()) << tr.status();
  for (int n : {1, 24, 26, 61}) {
    const std::vector<Image> video = MovingBar(n);
    TranslateOptions o;
    auto whole = (*tr)->Translate(video, o);
    ASSERT_TRUE(whole.ok()) << whole.status();
    for (int piece : {1, 7, 30}) {
      SCOPED_TRACE(::testing::Message() << "n " << n << " pieces of " << piece);
      auto stream = (*tr)->StartStream(o, nullptr);
      ASSERT_TRUE(stream.ok()) << stream.status();
      std::vector<RobotState> got;
      int finals = 0;
      for (int i = 0; i < n; i += piece) {
        const std::vector<Image> part(video.begin() + i, video.begin() + std::min(n, i + piece));
        EXPECT_EQ((*stream)->emitted(), int(got.size()));
        auto states = (*stream)->Push(part);
        ASSERT_TRUE(states.ok()) << states.status();
        finals += !states->empty();
        got.insert(got.end(), states->begin(), states->end());
      }
      auto rest = (*stream)->Close();
      ASSERT_TRUE(rest.ok()) << rest.status();
      got.insert(got.end(), rest->begin(), rest->end());
      ExpectStatesNear(got, whole->states);
      if (n > 50) {
        EXPECT_GT(finals, 0) << "states arrive before the stream ends";
      }
      EXPECT_FALSE((*stream)->Push({video[0]}).ok()) << "closed";
    }
  }
  auto empty = (*tr)->StartStream({}, nullptr);
  ASSERT_TRUE(empty.ok());
  ASSERT_TRUE((*empty)->Push({}).ok());
  EXPECT_TRUE(Contains((*empty)->Close().status(), "no frames"));
  TranslateOptions bad;
  bad.num_refs = 6;
  EXPECT_TRUE(Contains((*tr)->StartStream(bad, nullptr).status(), "num_refs"));
}

// The window agreement check: a window whose network answers lie, at the median, farther than
// the limit from its frames' references gets their mean states; the others keep the network's.
// A stream is judged window by window as the whole video is.
TEST_F(TranslatorTest, TheWindowCheckHandsWindowsFarFromTheirReferencesToThem) {
  const std::vector<Image> video = MovingBar(61);  // three windows
  TranslateOptions o;
  o.num_refs = 5;
  o.keep_refs = true;
  auto plain = tr_->Translate(video, o);
  ASSERT_TRUE(plain.ok()) << plain.status();
  const std::vector<double>& medians = plain->window_median_m;
  ASSERT_EQ(medians.size(), 3u);
  const double lo = *std::min_element(medians.begin(), medians.end());
  const double hi = *std::max_element(medians.begin(), medians.end());
  ASSERT_LT(lo, hi) << "the random model's windows must differ for this test";
  calib::Calibration c;
  c.window = {true, (lo + hi) / 2, "test"};
  auto tr = Translator::Create(store_.get(), engine_.get(), c);
  ASSERT_TRUE(tr.ok()) << tr.status();
  auto checked = (*tr)->Translate(video, o);
  ASSERT_TRUE(checked.ok()) << checked.status();
  EXPECT_EQ(checked->window_median_m, medians);
  const std::vector<RobotState> knn = (*tr)->KnnStates(plain->refs);
  const auto spans = v2t::WindowSpans(61, engine_->meta().arch.window, o.overlap);
  ASSERT_EQ(spans.size(), 3u);
  int handed = 0;
  for (size_t w = 0; w < spans.size(); ++w) {
    const bool trusted = medians[w] <= c.window.max_median_m;
    handed += !trusted;
    // The frames this window alone covers.
    const int begin = w == 0 ? 0 : spans[w - 1].first + spans[w - 1].second;
    const int end = w + 1 == spans.size() ? 61 : spans[w + 1].first;
    for (int f = begin; f < end; ++f) {
      const RobotState& want = trusted ? plain->states[size_t(f)] : knn[size_t(f)];
      for (int k = 0; k < kStateDim; ++k) {
        EXPECT_NEAR(checked->states[size_t(f)][k], want[k], 1e-5)
            << "window " << w << " frame " << f;
      }
    }
  }
  EXPECT_GE(handed, 1);
  EXPECT_LE(handed, 2);
  // Switched off with the gate (what calibration reads), and with no references to hand to.
  TranslateOptions off = o;
  off.context_gate = false;
  ExpectStatesNear((*tr)->Translate(video, off)->states, plain->states);
  TranslateOptions none;
  none.num_refs = 0;
  ExpectStatesNear((*tr)->Translate(video, none)->states, tr_->Translate(video, none)->states);
  // A stream, fed in pieces, gives the whole video's states.
  auto stream = (*tr)->StartStream(o, nullptr);
  ASSERT_TRUE(stream.ok()) << stream.status();
  std::vector<RobotState> got;
  for (int i = 0; i < 61; i += 7) {
    auto part = (*stream)->Push({video.begin() + i, video.begin() + std::min(61, i + 7)});
    ASSERT_TRUE(part.ok()) << part.status();
    got.insert(got.end(), part->begin(), part->end());
  }
  auto rest = (*stream)->Close();
  ASSERT_TRUE(rest.ok()) << rest.status();
  got.insert(got.end(), rest->begin(), rest->end());
  ExpectStatesNear(got, checked->states);
}

// A runner that counts what it ran and stops the translation when told to.
class CountingRunner : public WindowRunner {
 public:
  explicit CountingRunner(const v2t::Engine& e) : engine_(e) {}
  absl::Status Run(std::vector<v2t::Window> windows, std::vector<std::vector<float>>* outputs,
                   TranslateTimings* timings) override {
    ++calls;
    runs += int(windows.size());
    timings->queue_ms += 1;
    return engine_.Run(std::move(windows), outputs, timings);
  }
  absl::Status Alive() const override {
    return stop ? absl::DeadlineExceededError("stopped") : absl::OkStatus();
  }
  EngineRunner engine_;
  int calls = 0, runs = 0;
  bool stop = false;
};

TEST_F(TranslatorTest, WindowsRunOnTheCallersRunner) {
  CountingRunner runner(*engine_);
  const auto frames = RandomFrames(60, 3);
  TranslateOptions o;
  auto t = tr_->Translate(Encoded(frames), o, &runner);
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(runner.calls, 1);  // a video's windows go together
  EXPECT_EQ(runner.runs, int(v2t::WindowSpans(60, 25, o.overlap).size()));
  EXPECT_EQ(t->timings.queue_ms, 1);
  ExpectStatesNear(t->states, tr_->Translate(Encoded(frames), o)->states);
  runner.stop = true;
  EXPECT_EQ(tr_->Translate(Encoded(frames), o, &runner).status().code(),
            absl::StatusCode::kDeadlineExceeded);
  EXPECT_EQ(runner.calls, 1);
}

}  // namespace
}  // namespace vicx
