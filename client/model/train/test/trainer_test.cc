// The training data pipeline and whole training runs on a small synthetic store: neighbours
// from other episodes only and their cache, window sampling, a run whose loss falls and whose
// outputs load, resume after an interruption and after extending --steps, and refusals.
#include "client/model/train/trainer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <set>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/model/train/data.h"
#include "core/base/file_util.h"
#include "core/base/rng.h"
#include "core/base/safetensors.h"
#include "core/data/dataset.h"
#include "core/data/store.h"
#include "core/encoders/encoder.h"
#include "core/testing/test_tmp.h"
#include "core/v2t/engine.h"
#include "core/v2t/model.h"

namespace vicx::train {
namespace {

double Normal(Rng& rng) {
  const double u1 = std::max(rng.Uniform(), 1e-12), u2 = rng.Uniform();
  return std::sqrt(-2 * std::log(u1)) * std::cos(2 * M_PI * u2);
}

// A store shaped like the silhouette encoder's (1024 patch values + 256 global): states move
// along smooth random curves and each image vector is a fixed random linear map of the state
// plus a little noise, so the state is learnable from the image and neighbours in feature
// space are neighbours in state. `short_episodes` more episodes have 10 frames only.
// How a synthetic store shows its rollouts: with `look_seed` set, the image vectors come from
// their own random stream, so two stores of one `seed` and other looks hold the same states
// (the same rollouts in two arms). With `arm` set, ids are the datasets' "<task>-<arm>-s<seed>".
struct Look {
  uint64_t look_seed = 0;  // 0: one stream for states and images
  std::string arm;         // empty: ids "ep<e>" of the canonical arm
};

std::string MakeSyntheticStore(const std::string& dir, int episodes, int frames,
                               int short_episodes = 0, uint64_t seed = 1, const Look& look = {}) {
  auto encoder = MakeEncoder("silhouette");
  EXPECT_TRUE(encoder.ok());
  const int patch = (*encoder)->grid_h() * (*encoder)->grid_w() * (*encoder)->patch_dim();
  const int dim = (*encoder)->global_dim();
  Rng rng(seed), own_looks(look.look_seed);
  Rng& looks = look.look_seed ? own_looks : rng;
  std::vector<float> pmap(size_t(patch) * 4), gmap(size_t(dim) * 4),
      offset(static_cast<size_t>(dim));
  for (float& v : pmap) v = float(Normal(looks) * 0.5);
  for (float& v : gmap) v = float(Normal(looks));
  for (float& v : offset) v = float(Normal(looks) * 0.3);
  ShardData shard;
  shard.dim = dim;
  shard.patch_dim = patch;
  std::vector<StoreEpisode> eps;
  for (int e = 0; e < episodes + short_episodes; ++e) {
    const std::string task = e % 2 ? "reach" : "push";
    if (look.arm.empty()) {
      eps.push_back({absl::StrCat("ep", e), task, "canonical"});
    } else {
      eps.push_back({EpisodeId(task, look.arm, uint64_t(e)), task, look.arm});
    }
    const int len = e < episodes ? frames : 10;
    double w[4], ph[4], c[4];
    for (int k = 0; k < 4; ++k) {
      w[k] = rng.Uniform(0.05, 0.2);
      ph[k] = rng.Uniform(0, 2 * M_PI);
      c[k] = rng.Uniform(-0.1, 0.1);
    }
    for (int f = 0; f < len; ++f) {
      float s[4];
      for (int k = 0; k < 3; ++k) s[k] = float(c[k] + 0.3 * std::sin(w[k] * f + ph[k]));
      s[3] = float(0.5 + 0.5 * std::sin(w[3] * f + ph[3]));
      shard.states.insert(shard.states.end(), s, s + 4);
      for (int i = 0; i < patch; ++i) {
        double v = 0.02 * Normal(looks);
        for (int k = 0; k < 4; ++k) v += pmap[size_t(i) * 4 + size_t(k)] * s[k];
        shard.patches.push_back(float(v));
      }
      std::vector<double> g(static_cast<size_t>(dim));
      double norm = 0;
      for (int i = 0; i < dim; ++i) {
        double v = offset[size_t(i)] + 0.02 * Normal(looks);
        for (int k = 0; k < 4; ++k) v += gmap[size_t(i) * 4 + size_t(k)] * s[k];
        g[size_t(i)] = v;
        norm += v * v;
      }
      for (double v : g) shard.features.push_back(float(v / std::sqrt(norm)));
      shard.episode.push_back(uint32_t(e));
      shard.frame.push_back(uint32_t(f));
    }
  }
  const absl::Status st = WriteStore(dir, (*encoder)->id().ToString(), eps, {shard}, {});
  EXPECT_TRUE(st.ok()) << st;
  return dir;
}

TrainConfig TinyConfig(const std::string& store, const std::string& out, int64_t steps) {
  TrainConfig c;
  EXPECT_TRUE(ApplyPreset("cpu", &c).ok());
  c.store = store;
  c.out = out;
  c.arch.hidden = 32;
  c.arch.heads = 2;
  c.arch.ref_layers = 1;
  c.arch.temp_layers = 1;
  c.arch.rounds = 2;
  c.arch.mlp_ratio = 2;
  c.batch = 8;
  c.steps = steps;
  c.lr = 3e-3;
  c.log_every = 20;
  c.checkpoint_every = 25;
  c.threads = 1;
  c.progress = false;
  return c;
}

struct CsvRow {
  int64_t step;
  double loss;
};

std::vector<CsvRow> ReadCsv(const std::string& path) {
  auto text = ReadFile(path);
  EXPECT_TRUE(text.ok());
  std::vector<CsvRow> rows;
  bool header = true;
  for (absl::string_view line : absl::StrSplit(*text, '\n', absl::SkipEmpty())) {
    if (header) {
      EXPECT_EQ(line, "step,loss,state,smooth,vel,lr,grad_norm,seconds");
      header = false;
      continue;
    }
    std::vector<absl::string_view> f = absl::StrSplit(line, ',');
    EXPECT_EQ(f.size(), 8u);
    CsvRow r{};
    EXPECT_TRUE(absl::SimpleAtoi(f[0], &r.step));
    EXPECT_TRUE(absl::SimpleAtod(f[1], &r.loss));
    rows.push_back(r);
  }
  return rows;
}

TEST(TrainData, NeighboursComeFromOtherEpisodesAndAreCached) {
  const std::string tmp = vicx::testing::ScratchDir();
  const std::string dir = MakeSyntheticStore(tmp + "/store", 6, 30, 1);
  auto store = ReferenceStore::Open(dir);
  ASSERT_TRUE(store.ok()) << store.status();
  DataOptions o;
  o.max_refs = 4;
  o.cache_dir = tmp;
  auto data = LoadTrainingData(**store, dir, o);
  ASSERT_TRUE(data.ok()) << data.status();
  EXPECT_EQ(data->rows, 6 * 30 + 10);
  EXPECT_EQ(data->image_dim, 1280);
  EXPECT_EQ(data->num_episodes, 7);
  for (int64_t r = 0; r < data->rows; ++r) {
    for (int j = 0; j < 4; ++j) {
      const int32_t nb = data->neighbours[size_t(r) * 4 + size_t(j)];
      ASSERT_GE(nb, 0);
      EXPECT_NE(data->episode[size_t(nb)], data->episode[size_t(r)]) << "row " << r;
    }
  }
  EXPECT_TRUE(PathExists(tmp + "/" + kNeighboursFile));
  // Same key: read back, identical. Other N: recomputed.
  auto again = LoadTrainingData(**store, dir, o);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->neighbours, data->neighbours);
  o.max_refs = 2;
  auto two = LoadTrainingData(**store, dir, o);
  ASSERT_TRUE(two.ok());
  for (int64_t r = 0; r < data->rows; ++r) {
    EXPECT_EQ(two->neighbours[size_t(r) * 2], data->neighbours[size_t(r) * 4]);
  }

  // Windows are consecutive frames of one episode; the short episode is skipped.
  WindowSampler all_refs(*data, 25, 1.0, 3);
  EXPECT_EQ(all_refs.skipped_sequences(), 1);
  EXPECT_EQ(all_refs.num_windows(), 6 * (30 - 25 + 1));
  Batch b;
  all_refs.Sample(16, &b);
  for (int i = 0; i < 16; ++i) {
    for (int t = 0; t < 25; ++t) EXPECT_EQ(b.num_valid[size_t(i) * 25 + size_t(t)], 4);
  }
  WindowSampler few_refs(*data, 25, 0.0, 3);
  std::set<int64_t> counts;
  for (int k = 0; k < 10; ++k) {
    few_refs.Sample(8, &b);
    for (int i = 0; i < 8; ++i) {
      const int64_t n = b.num_valid[size_t(i) * 25];
      counts.insert(n);
      for (int t = 0; t < 25; ++t) EXPECT_EQ(b.num_valid[size_t(i) * 25 + size_t(t)], n);
      for (int j = int(n); j < 4; ++j)
        EXPECT_EQ(b.ref_image[(size_t(i) * 25 * 4 + size_t(j)) * 1280], 0.f);
    }
  }
  EXPECT_EQ(counts, (std::set<int64_t>{0, 1, 2, 3}));
  // Resuming the random stream reproduces the batches.
  const auto state = few_refs.rng_state();
  Batch x, y;
  few_refs.Sample(4, &x);
  few_refs.set_rng_state(state);
  few_refs.Sample(4, &y);
  EXPECT_EQ(x.query, y.query);
  EXPECT_EQ(x.num_valid, y.num_valid);
}

TEST(TrainData, AugmentedViewsGiveQueriesFromTheViewAndItsOwnNeighbours) {
  const std::string tmp = vicx::testing::ScratchDir();
  const std::string dir = MakeSyntheticStore(tmp + "/store", 6, 30, 0, 1, Look{1, ""});
  // Same episodes and frames, other image vectors: what an arm-morphed build of the same
  // dataset looks like to the trainer.
  const std::string view_dir = MakeSyntheticStore(tmp + "/view", 6, 30, 0, 1, Look{2, ""});
  auto store = ReferenceStore::Open(dir);
  ASSERT_TRUE(store.ok()) << store.status();
  DataOptions o;
  o.max_refs = 3;
  o.cache_dir = tmp;
  auto data = LoadTrainingData(**store, dir, o);
  ASSERT_TRUE(data.ok()) << data.status();
  ASSERT_TRUE(AddAugmentedView(**store, dir, view_dir, o, &*data).ok());
  ASSERT_EQ(data->views.size(), 1u);
  const TrainingData::View& v = data->views[0];
  EXPECT_TRUE(PathExists(tmp + "/neighbours-view0.bin"));
  for (int64_t r = 0; r < data->rows; ++r) {
    for (int j = 0; j < 3; ++j) {
      const int32_t nb = v.neighbours[size_t(r) * 3 + size_t(j)];
      ASSERT_GE(nb, 0);
      EXPECT_NE(data->episode[size_t(nb)], data->episode[size_t(r)]);
    }
  }
  EXPECT_NE(v.neighbours, data->neighbours);  // retrieved with the view's own features
  // Every window drawn from the view: queries are the view's rows, references the main store's.
  WindowSampler sampler(*data, 25, 1.0, 5, /*view_prob=*/1.0);
  Batch b;
  sampler.Sample(4, &b);
  const size_t d = 1280;
  for (size_t f = 0; f < 4 * 25; ++f) {
    bool in_view = false;
    for (int64_t r = 0; r < data->rows && !in_view; ++r) {
      in_view =
          std::equal(b.query.begin() + ptrdiff_t(f * d), b.query.begin() + ptrdiff_t(f * d + d),
                     v.images.begin() + ptrdiff_t(size_t(r) * d));
    }
    EXPECT_TRUE(in_view) << "frame " << f;
  }
  bool ref_from_main = false;
  for (int64_t r = 0; r < data->rows && !ref_from_main; ++r) {
    ref_from_main = std::equal(b.ref_image.begin(), b.ref_image.begin() + ptrdiff_t(d),
                               data->images.begin() + ptrdiff_t(size_t(r) * d));
  }
  EXPECT_TRUE(ref_from_main);
  // A store of other frames is not a view.
  const std::string other = MakeSyntheticStore(tmp + "/other", 6, 31);
  const absl::Status st = AddAugmentedView(**store, dir, other, o, &*data);
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("--augment-stores"), absl::string_view::npos) << st;
}

TEST(TrainData, AViewOfSomeRolloutsInAnotherArmGivesWindowsOfThoseRolloutsOnly) {
  const std::string tmp = vicx::testing::ScratchDir();
  const std::string dir = MakeSyntheticStore(tmp + "/store", 6, 30, 0, 1, Look{1, "canonical"});
  // The first four rollouts rendered in another arm.
  const std::string view_dir =
      MakeSyntheticStore(tmp + "/family", 4, 30, 0, 1, Look{2, "family:3"});
  auto store = ReferenceStore::Open(dir);
  ASSERT_TRUE(store.ok()) << store.status();
  DataOptions o;
  o.max_refs = 3;
  o.cache_dir = tmp;
  o.own_refs = true;
  auto data = LoadTrainingData(**store, dir, o);
  ASSERT_TRUE(data.ok()) << data.status();
  const absl::Status added = AddAugmentedView(**store, dir, view_dir, o, &*data);
  ASSERT_TRUE(added.ok()) << added;
  const TrainingData::View& v = data->views[0];
  EXPECT_EQ(v.rows(), 4 * 30);
  EXPECT_EQ(v.embodiments, std::vector<std::string>{"family:3"});
  for (int64_t r = 0; r < data->rows; ++r) {
    const int32_t vr = v.row_of[size_t(r)];
    EXPECT_EQ(vr >= 0, data->episode[size_t(r)] < 4) << "row " << r;
    if (vr < 0) continue;
    for (int j = 0; j < 3; ++j) {
      // Never the canonical frames of its own rollout: those would give its state away.
      const int32_t nb = v.neighbours[size_t(vr) * 3 + size_t(j)];
      ASSERT_GE(nb, 0);
      EXPECT_NE(data->episode[size_t(nb)], data->episode[size_t(r)]);
    }
  }
  ASSERT_EQ(v.own_neighbours.size(), size_t(v.rows()) * 3);
  for (int64_t vr = 0; vr < v.rows(); ++vr) {
    for (int j = 0; j < 3; ++j) {
      // The arm's own pool: other rollouts of the view.
      const int32_t nb = v.own_neighbours[size_t(vr) * 3 + size_t(j)];
      ASSERT_GE(nb, 0);
      ASSERT_LT(nb, v.rows());
      EXPECT_NE(data->episode[size_t(v.main_row[size_t(nb)])],
                data->episode[size_t(v.main_row[size_t(vr)])]);
    }
  }
  EXPECT_TRUE(PathExists(tmp + "/neighbours-view0-own.bin"));
  WindowSampler own(*data, 25, 1.0, 5, /*view_prob=*/1.0, {}, /*own_refs_prob=*/1.0);
  Batch ob;
  own.Sample(2, &ob);
  for (size_t slot = 0; slot < 2 * 25 * 3; ++slot) {
    int64_t found = -1;
    for (int64_t vr = 0; vr < v.rows() && found < 0; ++vr) {
      if (std::equal(ob.ref_image.begin() + ptrdiff_t(slot * 1280),
                     ob.ref_image.begin() + ptrdiff_t(slot * 1280 + 1280),
                     v.images.begin() + ptrdiff_t(size_t(vr) * 1280))) {
        found = vr;
      }
    }
    ASSERT_GE(found, 0) << "reference " << slot << " is not from the view's own arm";
    EXPECT_TRUE(std::equal(
        ob.ref_state.begin() + ptrdiff_t(slot * 4), ob.ref_state.begin() + ptrdiff_t(slot * 4 + 4),
        data->states.begin() + ptrdiff_t(size_t(v.main_row[size_t(found)]) * 4)));
  }

  WindowSampler sampler(*data, 25, 1.0, 5, /*view_prob=*/1.0);
  EXPECT_EQ(sampler.view_windows(0), 4 * (30 - 25 + 1));
  Batch b;
  sampler.Sample(8, &b);
  const size_t d = 1280;
  for (size_t f = 0; f < 8 * 25; ++f) {
    int64_t main_row = -1;
    for (int64_t r = 0; r < data->rows && main_row < 0; ++r) {
      const int32_t vr = v.row_of[size_t(r)];
      if (vr >= 0 &&
          std::equal(b.query.begin() + ptrdiff_t(f * d), b.query.begin() + ptrdiff_t(f * d + d),
                     v.images.begin() + ptrdiff_t(size_t(vr) * d))) {
        main_row = r;
      }
    }
    ASSERT_GE(main_row, 0) << "frame " << f << " is not a view frame";
    EXPECT_TRUE(std::equal(b.target.begin() + ptrdiff_t(f * 4),
                           b.target.begin() + ptrdiff_t(f * 4 + 4),
                           data->states.begin() + ptrdiff_t(size_t(main_row) * 4)))
        << "frame " << f << " has another rollout's state";
  }

  // Other rollouts under the same ids are not a view of these; nor are rollouts it lacks.
  const std::string other = MakeSyntheticStore(tmp + "/other", 4, 30, 0, 7, Look{2, "family:3"});
  absl::Status st = AddAugmentedView(**store, dir, other, o, &*data);
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("not the same rollout"), absl::string_view::npos) << st;
  const std::string unrelated = MakeSyntheticStore(tmp + "/unrelated", 4, 30, 0, 1, Look{2, ""});
  st = AddAugmentedView(**store, dir, unrelated, o, &*data);
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("holds none of the rollouts"), absl::string_view::npos) << st;
}

TEST(TrainData, ShiftMovesPatchAndGlobalGridsAlike) {
  // A 4 x 4 grid with 2-value patches and a 16-value global grid; one "arm" cell at (1, 1).
  ShiftOptions s{1.0, 1, 4, 4, 2, 16};
  std::vector<float> v(4 * 4 * 2 + 16, 0.f);
  v[(1 * 4 + 1) * 2] = 1.f;
  v[(1 * 4 + 1) * 2 + 1] = 0.5f;
  for (int i = 0; i < 16; ++i) v[32 + i] = -1.f / std::sqrt(240.f);
  v[32 + 1 * 4 + 1] = 15.f / std::sqrt(240.f);  // centred, unit norm, like the encoder's
  std::vector<float> moved = v;
  ShiftImageVector(s, 1, -1, moved.data());  // down one row, left one column
  for (int c = 0; c < 16; ++c) {
    const bool arm = c == 2 * 4 + 0;
    EXPECT_EQ(moved[size_t(c) * 2], arm ? 1.f : 0.f) << c;
    EXPECT_EQ(moved[size_t(c) * 2 + 1], arm ? 0.5f : 0.f) << c;
    EXPECT_NEAR(moved[32 + size_t(c)], v[32 + (arm ? 5 : 0)], 1e-6) << c;
  }
  // Shifted out of the grid: nothing left, the global feature is all background (zero).
  ShiftImageVector(s, 3, 3, moved.data());
  for (float x : moved) EXPECT_EQ(x, 0.f);
}

TEST(TrainData, ShiftedWindowsMoveQueriesAndReferencesTogether) {
  const std::string tmp = vicx::testing::ScratchDir();
  const std::string dir = MakeSyntheticStore(tmp + "/store", 6, 30);
  auto store = ReferenceStore::Open(dir);
  ASSERT_TRUE(store.ok()) << store.status();
  DataOptions o;
  o.max_refs = 2;
  auto data = LoadTrainingData(**store, dir, o);
  ASSERT_TRUE(data.ok()) << data.status();
  const ShiftOptions never{0.0, 2, 16, 16, 4, 256}, always{1.0, 2, 16, 16, 4, 256};
  WindowSampler plain(*data, 25, 1.0, 9, 0, never), shifted(*data, 25, 1.0, 9, 0, always);
  Batch a, b;
  plain.Sample(1, &a);
  shifted.Sample(1, &b);
  EXPECT_EQ(a.target, b.target);  // same windows: the shift draws come after them
  // Some (dy, dx) in [-2, 2]^2 maps every query and reference of the window to its shifted twin.
  const size_t d = 1280;
  int found = 0;
  for (int dy = -2; dy <= 2; ++dy) {
    for (int dx = -2; dx <= 2; ++dx) {
      if (dy == 0 && dx == 0) continue;
      Batch c = a;
      for (size_t f = 0; f < 25; ++f) {
        ShiftImageVector(always, dy, dx, &c.query[f * d]);
        for (size_t j = 0; j < 2; ++j)
          ShiftImageVector(always, dy, dx, &c.ref_image[(f * 2 + j) * d]);
      }
      found += c.query == b.query && c.ref_image == b.ref_image;
    }
  }
  EXPECT_EQ(found, 1);
}

TEST(Trainer, TrainsExportsAndResumes) {
  const std::string tmp = vicx::testing::ScratchDir();
  const std::string store = MakeSyntheticStore(tmp + "/store", 20, 30, 1);
  const std::string out = tmp + "/run";
  auto sum = RunTraining(TinyConfig(store, out, 60));
  ASSERT_TRUE(sum.ok()) << sum.status();
  EXPECT_TRUE(sum->complete);
  EXPECT_EQ(sum->step, 60);
  std::vector<CsvRow> rows = ReadCsv(out + "/" + kLossCsv);
  ASSERT_EQ(rows.size(), 60u);
  double first = 0, last = 0;
  for (int i = 0; i < 5; ++i) first += rows[size_t(i)].loss / 5;
  for (int i = 30; i < 60; ++i) last += rows[size_t(i)].loss / 30;
  EXPECT_LT(last, 0.5 * first) << "first " << first << " last half " << last;
  for (const char* f : {kCheckpointFile, kLossPng, kWeightsFile, "model.json", kNeighboursFile})
    EXPECT_TRUE(PathExists(out + "/" + f)) << f;

  auto meta = v2t::ReadModelJson(out + "/model.json");
  ASSERT_TRUE(meta.ok()) << meta.status();
  EXPECT_EQ(meta->arch.hidden, 32);
  EXPECT_EQ(meta->arch.image_dim, 1280);
  EXPECT_EQ(meta->layout.grid_h * meta->layout.grid_w * meta->layout.patch_dim, 1024);
  EXPECT_NE(meta->training_json.find("\"refs_sampling\""), std::string::npos);
  EXPECT_NE(meta->training_json.find("\"push\""), std::string::npos);
  auto tensors = ReadSafetensors(out + "/" + kWeightsFile);
  ASSERT_TRUE(tensors.ok());
  const auto expected = v2t::ExpectedTensors(meta->arch);
  ASSERT_EQ(tensors->size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ((*tensors)[i].name, expected[i].first);
    EXPECT_EQ((*tensors)[i].shape, expected[i].second);
  }
  auto engine = v2t::Engine::Load(out);
  EXPECT_TRUE(engine.ok()) << engine.status();

  // A larger --steps continues from the checkpoint without repeating a step.
  auto more = RunTraining(TinyConfig(store, out, 80));
  ASSERT_TRUE(more.ok()) << more.status();
  EXPECT_EQ(more->start_step, 60);
  EXPECT_EQ(more->step, 80);
  rows = ReadCsv(out + "/" + kLossCsv);
  ASSERT_EQ(rows.size(), 80u);
  for (size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(rows[i].step, int64_t(i) + 1);

  // A different run definition is refused, naming the flag.
  TrainConfig other = TinyConfig(store, out, 80);
  other.arch.hidden = 64;
  auto refused = RunTraining(other);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("--hidden"), absl::string_view::npos)
      << refused.status();
  // Fewer steps than done already, too.
  auto fewer = RunTraining(TinyConfig(store, out, 40));
  ASSERT_FALSE(fewer.ok());
  EXPECT_NE(fewer.status().message().find("--steps"), absl::string_view::npos);
}

TEST(Trainer, InterruptedRunEndsWhereAnUninterruptedOneDoes) {
  const std::string tmp = vicx::testing::ScratchDir();
  const std::string store = MakeSyntheticStore(tmp + "/store", 8, 30);
  TrainConfig straight = TinyConfig(store, tmp + "/straight", 30);
  ASSERT_TRUE(RunTraining(straight).ok());
  TrainConfig cut = TinyConfig(store, tmp + "/cut", 30);
  cut.checkpoint_every = 7;
  cut.stop_after = 12;  // checkpoints at 7 and 12, then stops
  auto first = RunTraining(cut);
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_FALSE(first->complete);
  EXPECT_EQ(first->step, 12);
  EXPECT_FALSE(PathExists(tmp + "/cut/model.json"));
  cut.stop_after = -1;
  auto rest = RunTraining(cut);
  ASSERT_TRUE(rest.ok()) << rest.status();
  EXPECT_TRUE(rest->complete);
  const std::vector<CsvRow> a = ReadCsv(tmp + "/straight/" + kLossCsv);
  const std::vector<CsvRow> b = ReadCsv(tmp + "/cut/" + kLossCsv);
  ASSERT_EQ(a.size(), 30u);
  ASSERT_EQ(b.size(), 30u);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(b[i].step, a[i].step);
    EXPECT_NEAR(b[i].loss, a[i].loss, 1e-6 * std::max(1.0, a[i].loss)) << "step " << a[i].step;
  }
  auto wa = ReadSafetensors(tmp + "/straight/" + kWeightsFile);
  auto wb = ReadSafetensors(tmp + "/cut/" + kWeightsFile);
  ASSERT_TRUE(wa.ok() && wb.ok());
  for (size_t i = 0; i < wa->size(); ++i) {
    for (size_t k = 0; k < (*wa)[i].data.size(); ++k)
      ASSERT_NEAR((*wa)[i].data[k], (*wb)[i].data[k], 1e-5) << (*wa)[i].name;
  }
}

TEST(Trainer, RefusesALockedOutputAndBadConfigs) {
  const std::string tmp = vicx::testing::ScratchDir();
  const std::string store = MakeSyntheticStore(tmp + "/store", 3, 30);
  ASSERT_TRUE(MakeDirs(tmp + "/run").ok());
  {
    auto lock = FileLock::Acquire(tmp + "/run/.lock");
    ASSERT_TRUE(lock.ok());
    auto r = RunTraining(TinyConfig(store, tmp + "/run", 5));
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition) << r.status();
  }
  TrainConfig c = TinyConfig(store, tmp + "/run", 5);
  c.arch.heads = 3;
  EXPECT_NE(ValidateTrainConfig(c).message().find("--heads"), absl::string_view::npos);
  c = TinyConfig(store, tmp + "/run", 5);
  c.full_refs_prob = 1.5;
  EXPECT_NE(ValidateTrainConfig(c).message().find("--full-refs-prob"), absl::string_view::npos);
  c = TinyConfig(store, tmp + "/run", 5);
  c.arch.window = 40;  // longer than every episode
  auto r = RunTraining(c);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("--window"), absl::string_view::npos) << r.status();
  TrainConfig p;
  EXPECT_TRUE(ApplyPreset("paper", &p).ok());
  EXPECT_EQ(p.arch.hidden, 256);
  EXPECT_EQ(p.steps, 8000);
  EXPECT_FALSE(ApplyPreset("gpu", &p).ok());
}

// Not a test: writes a store shaped like the real one for timing vicx-train, e.g.
//   VICX_SYNTH_STORE=/tmp/s VICX_SYNTH_EPISODES=40 vicx_train_test
//       --gtest_also_run_disabled_tests --gtest_filter='*WriteSyntheticStore'
TEST(Trainer, DISABLED_WriteSyntheticStore) {
  const char* dir = std::getenv("VICX_SYNTH_STORE");
  ASSERT_NE(dir, nullptr);
  const char* eps = std::getenv("VICX_SYNTH_EPISODES");
  MakeSyntheticStore(dir, eps ? std::atoi(eps) : 40, 500);
}

}  // namespace
}  // namespace vicx::train
