#include "core/data/store.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>

#include "core/base/file_util.h"
#include "core/base/rng.h"
#include "core/encoders/arm_mask.h"
#include "core/encoders/encoder.h"
#include "core/testing/test_tmp.h"

namespace vicx {
namespace {

std::vector<float> RandomUnit(Rng& rng, int n, int dim) {
  std::vector<float> v(size_t(n) * dim);
  for (int i = 0; i < n; ++i) {
    double norm = 0;
    for (int d = 0; d < dim; ++d) {
      const float x = float(rng.Uniform(-1, 1));
      v[size_t(i) * dim + d] = x;
      norm += double(x) * x;
    }
    for (int d = 0; d < dim; ++d) v[size_t(i) * dim + d] /= float(std::sqrt(norm));
  }
  return v;
}

// A store of `shards` shards; entry (s, r) belongs to episode "ep<e>" with e = (s * 7 + r) % 10,
// tasks alternate "reach"/"basketball" by episode, its state encodes (s, r).
struct Fixture {
  std::string dir;
  std::vector<StoreEpisode> episodes;
  std::vector<ShardData> shards;
};

Fixture MakeStore(int n_per_shard, int num_shards, int dim, FeatureDtype dtype, uint64_t seed = 1) {
  Fixture f;
  f.dir = JoinPath(testing::ScratchDir(), "store");
  for (int e = 0; e < 10; ++e) {
    f.episodes.push_back({"ep" + std::to_string(e), e % 2 ? "basketball" : "reach",
                          e < 8 ? "canonical" : "industrial"});
  }
  Rng rng(seed);
  for (int s = 0; s < num_shards; ++s) {
    ShardData d;
    d.dim = dim;
    d.patch_dim = 3;
    d.features = RandomUnit(rng, n_per_shard, dim);
    for (int r = 0; r < n_per_shard; ++r) {
      d.patches.insert(d.patches.end(), {float(s), float(r), 0.25f});
      d.states.insert(d.states.end(), {float(s), float(r), 0.1f * r, 0.5f});
      d.episode.push_back(uint32_t((s * 7 + r) % 10));
      d.frame.push_back(uint32_t(r));
    }
    f.shards.push_back(d);
  }
  StoreWriteOptions o;
  o.dtype = dtype;
  EXPECT_TRUE(WriteStore(f.dir, "test-encoder/v1[]{}", f.episodes, f.shards, o).ok());
  return f;
}

// Brute force over the in-memory shards, same tie-breaking as the store.
std::vector<Hit> BruteForce(const Fixture& f, const float* q, int k, const SearchFilter& filter) {
  std::vector<Hit> all;
  for (size_t s = 0; s < f.shards.size(); ++s) {
    const ShardData& d = f.shards[s];
    for (size_t r = 0; r < d.size(); ++r) {
      const StoreEpisode& ep = f.episodes[d.episode[r]];
      if (std::count(filter.exclude_episodes.begin(), filter.exclude_episodes.end(), ep.id))
        continue;
      if (!filter.tasks.empty() && !std::count(filter.tasks.begin(), filter.tasks.end(), ep.task))
        continue;
      if (!filter.embodiments.empty() &&
          !std::count(filter.embodiments.begin(), filter.embodiments.end(), ep.embodiment)) {
        continue;
      }
      double dot = 0;
      for (int i = 0; i < d.dim; ++i) dot += double(q[i]) * d.features[r * d.dim + i];
      all.push_back({uint32_t(s), uint32_t(r), float(dot)});
    }
  }
  std::sort(all.begin(), all.end(), [](const Hit& a, const Hit& b) {
    if (a.score != b.score) return a.score > b.score;
    return a.shard != b.shard ? a.shard < b.shard : a.row < b.row;
  });
  if (int(all.size()) > k) all.resize(size_t(k));
  return all;
}

void ExpectSameHits(const std::vector<Hit>& got, const std::vector<Hit>& want, float tol) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_NEAR(got[i].score, want[i].score, tol) << "rank " << i;
    if (tol == 0) {
      EXPECT_EQ(got[i].shard, want[i].shard) << "rank " << i;
      EXPECT_EQ(got[i].row, want[i].row) << "rank " << i;
    }
  }
}

TEST(Store, ExactSearchEqualsBruteForceAcrossShardsAndBlocks) {
  // 5000 rows per shard crosses the 4096-row GEMM block boundary.
  Fixture f = MakeStore(5000, 3, 32, FeatureDtype::kF32);
  auto store = ReferenceStore::Open(f.dir);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_EQ((*store)->size(), 15000);
  Rng rng(7);
  const std::vector<float> q = RandomUnit(rng, 25, 32);
  // k = 200 is the re-ranking's wide search: its per-query buffer is cut back many times.
  for (int k : {5, 200}) {
    for (int threads : {1, 2}) {
      std::vector<std::vector<Hit>> hits;
      ASSERT_TRUE((*store)->Search(q.data(), 25, k, {}, &hits, threads).ok());
      for (int i = 0; i < 25; ++i) {
        // Float GEMM vs double dot products: compare scores with a tolerance and the entries.
        const auto want = BruteForce(f, &q[size_t(i) * 32], k, {});
        ASSERT_EQ(hits[size_t(i)].size(), size_t(k));
        for (int r = 0; r < k; ++r) {
          EXPECT_NEAR(hits[size_t(i)][size_t(r)].score, want[size_t(r)].score, 1e-5);
          EXPECT_EQ(hits[size_t(i)][size_t(r)].row, want[size_t(r)].row) << "k " << k;
          EXPECT_EQ(hits[size_t(i)][size_t(r)].shard, want[size_t(r)].shard) << "k " << k;
        }
      }
    }
  }
}

TEST(Store, ShardMergeIsOrderedAndTiesAreDeterministic) {
  Fixture f = MakeStore(50, 4, 8, FeatureDtype::kF32);
  // Make every shard's row 3 an exact copy of the query: four ties at score 1.
  std::vector<float> q(f.shards[0].features.begin() + 3 * 8, f.shards[0].features.begin() + 4 * 8);
  for (auto& s : f.shards) std::copy(q.begin(), q.end(), s.features.begin() + 3 * 8);
  const std::string dir = f.dir + "-ties";
  ASSERT_TRUE(WriteStore(dir, "test-encoder/v1[]{}", f.episodes, f.shards, {}).ok());
  auto store = ReferenceStore::Open(dir);
  ASSERT_TRUE(store.ok());
  std::vector<std::vector<Hit>> hits;
  ASSERT_TRUE((*store)->Search(q.data(), 1, 6, {}, &hits, 2).ok());
  ASSERT_EQ(hits[0].size(), 6u);
  for (uint32_t s = 0; s < 4; ++s) {
    EXPECT_EQ(hits[0][s].shard, s);
    EXPECT_EQ(hits[0][s].row, 3u);
  }
  for (size_t i = 1; i < hits[0].size(); ++i) EXPECT_GE(hits[0][i - 1].score, hits[0][i].score);
  // The hit's payload is the stored entry.
  EXPECT_EQ((*store)->state(hits[0][2])[0], 2.f);
  EXPECT_EQ((*store)->frame(hits[0][2]), 3u);
}

TEST(Store, NonFiniteScoresAreNeverHits) {
  // A NaN breaks the ordering the partial top-k relies on; such rows (or a NaN query) must be
  // skipped, not sorted.
  Fixture f = MakeStore(300, 2, 8, FeatureDtype::kF32);
  for (int r = 0; r < 40; ++r) f.shards[0].features[size_t(r) * 8 + 1] = std::nanf("");
  const std::string dir = f.dir + "-nan";
  ASSERT_TRUE(WriteStore(dir, "test-encoder/v1[]{}", f.episodes, f.shards, {}).ok());
  auto store = ReferenceStore::Open(dir);
  ASSERT_TRUE(store.ok()) << store.status();
  const std::vector<float> q(f.shards[1].features.begin(), f.shards[1].features.begin() + 8);
  std::vector<std::vector<Hit>> hits;
  ASSERT_TRUE((*store)->Search(q.data(), 1, 200, {}, &hits, 2).ok());
  ASSERT_EQ(hits[0].size(), 200u);
  for (size_t i = 0; i < hits[0].size(); ++i) {
    EXPECT_FALSE(hits[0][i].shard == 0 && hits[0][i].row < 40) << "NaN row " << hits[0][i].row;
    EXPECT_TRUE(std::isfinite(hits[0][i].score));
    if (i > 0) {
      EXPECT_GE(hits[0][i - 1].score, hits[0][i].score);
    }
  }
  const std::vector<float> nan_query(8, std::nanf(""));
  ASSERT_TRUE((*store)->Search(nan_query.data(), 1, 5, {}, &hits, 1).ok());
  EXPECT_TRUE(hits[0].empty());
}

TEST(Store, FiltersExcludeEpisodesTasksAndEmbodiments) {
  Fixture f = MakeStore(300, 2, 16, FeatureDtype::kF32);
  auto store = ReferenceStore::Open(f.dir);
  ASSERT_TRUE(store.ok());
  Rng rng(3);
  const std::vector<float> q = RandomUnit(rng, 10, 16);
  SearchFilter filter;
  filter.exclude_episodes = {"ep0", "ep3", "ep4"};
  filter.tasks = {"reach"};            // even episodes
  filter.embodiments = {"canonical"};  // ep0..ep7
  std::vector<std::vector<Hit>> hits;
  ASSERT_TRUE((*store)->Search(q.data(), 10, 8, filter, &hits).ok());
  for (int i = 0; i < 10; ++i) {
    ExpectSameHits(hits[size_t(i)], BruteForce(f, &q[size_t(i) * 16], 8, filter), 1e-5f);
    for (const Hit& h : hits[size_t(i)]) {
      const std::string& id = (*store)->episode(h).id;
      EXPECT_TRUE(id == "ep2" || id == "ep6") << id;
    }
  }
  // A filter that leaves nothing gives empty results, not an error.
  filter.tasks = {"no-such-task"};
  ASSERT_TRUE((*store)->Search(q.data(), 10, 8, filter, &hits).ok());
  EXPECT_TRUE(hits[0].empty());
}

TEST(Store, Float16FeaturesSearchLikeFloat32) {
  Fixture f = MakeStore(2000, 2, 64, FeatureDtype::kF16);
  auto store = ReferenceStore::Open(f.dir);
  ASSERT_TRUE(store.ok());
  EXPECT_EQ((*store)->dtype(), FeatureDtype::kF16);
  Rng rng(9);
  const std::vector<float> q = RandomUnit(rng, 5, 64);
  std::vector<std::vector<Hit>> hits;
  ASSERT_TRUE((*store)->Search(q.data(), 5, 5, {}, &hits).ok());
  for (int i = 0; i < 5; ++i) {
    const auto want = BruteForce(f, &q[size_t(i) * 64], 5, {});
    for (int r = 0; r < 5; ++r)
      EXPECT_NEAR(hits[size_t(i)][size_t(r)].score, want[size_t(r)].score, 5e-3);
  }
}

TEST(Store, AppendShardAddsEpisodesWithoutTouchingExistingShards) {
  Fixture f = MakeStore(100, 2, 8, FeatureDtype::kF32);
  const std::string shard0 = *ReadFile(JoinPath(f.dir, "shard-00000.bin"));
  ShardData extra;
  extra.dim = 8;
  extra.patch_dim = 3;
  Rng rng(5);
  extra.features = RandomUnit(rng, 20, 8);
  extra.patches.assign(20 * 3, 1.f);
  for (int r = 0; r < 20; ++r) {
    extra.states.insert(extra.states.end(), {9.f, float(r), 0.f, 1.f});
    extra.episode.push_back(10);  // the new episode
    extra.frame.push_back(uint32_t(r));
  }
  ASSERT_TRUE(AppendShard(f.dir, {{"new-ep", "door-close", "industrial"}}, extra).ok());
  auto store = ReferenceStore::Open(f.dir);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_EQ((*store)->num_shards(), 3);
  EXPECT_EQ((*store)->size(), 220);
  EXPECT_EQ(*ReadFile(JoinPath(f.dir, "shard-00000.bin")), shard0);
  std::vector<std::vector<Hit>> hits;
  SearchFilter only_new;
  only_new.tasks = {"door-close"};
  ASSERT_TRUE((*store)->Search(extra.features.data(), 1, 1, only_new, &hits).ok());
  EXPECT_EQ((*store)->episode(hits[0][0]).id, "new-ep");
  EXPECT_EQ(hits[0][0].shard, 2u);
  // The same episode again is refused.
  EXPECT_EQ(AppendShard(f.dir, {{"new-ep", "door-close", "industrial"}}, extra).code(),
            absl::StatusCode::kAlreadyExists);
  // A shard of another dimension is refused.
  extra.dim = 4;
  EXPECT_FALSE(AppendShard(f.dir, {{"other", "reach", "canonical"}}, extra).ok());
}

TEST(Store, ImageVectorIsPatchesThenGlobalFeature) {
  for (FeatureDtype dtype : {FeatureDtype::kF32, FeatureDtype::kF16}) {
    Fixture f = MakeStore(10, 2, 8, dtype);
    auto store = ReferenceStore::Open(f.dir);
    ASSERT_TRUE(store.ok()) << store.status();
    ASSERT_EQ((*store)->patch_dim(), 3);
    ASSERT_EQ((*store)->image_dim(), 11);
    const Hit h{1, 7, 0};
    std::vector<float> v(11);
    (*store)->image_vector(h, v.data());
    EXPECT_EQ(v[0], 1.f);
    EXPECT_EQ(v[1], 7.f);
    EXPECT_EQ(v[2], 0.25f);
    for (int i = 0; i < 8; ++i) EXPECT_NEAR(v[3 + i], f.shards[1].features[7 * 8 + i], 1e-3);
    EXPECT_EQ((*store)->episode_index(h), uint32_t((1 * 7 + 7) % 10));
  }
}

class CorruptStore : public ::testing::Test {
 protected:
  void SetUp() override {
    f_ = MakeStore(64, 2, 8, FeatureDtype::kF32);
    original_ = nlohmann::json::parse(*ReadFile(JoinPath(f_.dir, "manifest.json")));
  }
  std::string OpenError(bool checksums = true) {
    auto s = ReferenceStore::Open(f_.dir, checksums);
    EXPECT_FALSE(s.ok());
    return std::string(s.status().message());
  }
  nlohmann::json Manifest() { return original_; }
  void Write(const nlohmann::json& j) {
    ASSERT_TRUE(WriteFileAtomic(JoinPath(f_.dir, "manifest.json"), j.dump()).ok());
  }
  Fixture f_;
  nlohmann::json original_;
};

TEST_F(CorruptStore, FlippedByteInAShardFailsItsChecksum) {
  const std::string path = JoinPath(f_.dir, "shard-00001.bin");
  std::string bytes = *ReadFile(path);
  bytes[bytes.size() - 100] ^= 1;
  ASSERT_TRUE(WriteFileAtomic(path, bytes).ok());
  EXPECT_NE(OpenError().find("shard-00001.bin' fails its sha256 check"), std::string::npos);
}

TEST_F(CorruptStore, TruncatedShard) {
  const std::string path = JoinPath(f_.dir, "shard-00000.bin");
  std::string bytes = *ReadFile(path);
  ASSERT_TRUE(WriteFileAtomic(path, bytes.substr(0, bytes.size() - 4)).ok());
  EXPECT_NE(OpenError(false).find("bytes, the manifest says"), std::string::npos);
}

TEST_F(CorruptStore, MissingShard) {
  ASSERT_TRUE(RemoveAll(JoinPath(f_.dir, "shard-00001.bin")).ok());
  EXPECT_NE(OpenError().find("is missing"), std::string::npos);
}

TEST_F(CorruptStore, ManifestFieldsAreValidated) {
  auto m = Manifest();
  m["feature_dim"] = 9;
  Write(m);
  EXPECT_NE(OpenError().find("size does not match"), std::string::npos);
  m = Manifest();
  m["format"] = "something";
  Write(m);
  EXPECT_NE(OpenError().find("field 'format'"), std::string::npos);
  m = Manifest();
  m["shards"][0]["file"] = "../../etc/passwd";
  Write(m);
  EXPECT_NE(OpenError().find("file must be 'shard-00000.bin'"), std::string::npos);
  m = Manifest();
  m["episodes"].erase(9);
  Write(m);
  EXPECT_NE(OpenError().find("unknown episode"), std::string::npos);
  ASSERT_TRUE(WriteFileAtomic(JoinPath(f_.dir, "manifest.json"), "{").ok());
  EXPECT_NE(OpenError().find("not a valid JSON object"), std::string::npos);
}

TEST(Store, ArmMorphIsRecordedAndKeptByAppend) {
  Fixture f = MakeStore(20, 2, 8, FeatureDtype::kF32);
  EXPECT_EQ((*ReferenceStore::Open(f.dir))->arm_morph(), 0);
  for (int morph : {2, -3, 16, -16}) {
    const std::string dir = f.dir + "-morph" + std::to_string(morph);
    StoreWriteOptions o;
    o.arm_morph = morph;
    ASSERT_TRUE(WriteStore(dir, "test-encoder/v1[]{}", f.episodes, f.shards, o).ok());
    auto store = ReferenceStore::Open(dir);
    ASSERT_TRUE(store.ok()) << store.status();
    EXPECT_EQ((*store)->arm_morph(), morph);
  }
  // Appending a shard keeps the store's morph.
  const std::string dir = f.dir + "-morph2";
  ShardData extra = f.shards[0];
  std::fill(extra.episode.begin(), extra.episode.end(), 10u);
  ASSERT_TRUE(AppendShard(dir, {{"new-ep", "reach", "canonical"}}, extra).ok());
  auto store = ReferenceStore::Open(dir);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_EQ((*store)->num_shards(), 3);
  EXPECT_EQ((*store)->arm_morph(), 2);
}

TEST(Store, WriteRefusesAnArmMorphOutOfRange) {
  Fixture f = MakeStore(10, 1, 4, FeatureDtype::kF32);
  for (int morph : {17, -17}) {
    StoreWriteOptions o;
    o.arm_morph = morph;
    const std::string dir = f.dir + "-bad" + std::to_string(morph);
    const absl::Status st = WriteStore(dir, "e", f.episodes, f.shards, o);
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;
    EXPECT_NE(st.message().find("arm_morph"), absl::string_view::npos) << st;
    EXPECT_FALSE(PathExists(dir));
  }
}

TEST_F(CorruptStore, ArmMorphOutOfRangeOrMissing) {
  for (const nlohmann::json& bad : {nlohmann::json(17), nlohmann::json(-17), nlohmann::json("2"),
                                    nlohmann::json(1.5), nlohmann::json(nullptr)}) {
    auto m = Manifest();
    m["arm_morph"] = bad;
    Write(m);
    EXPECT_NE(OpenError().find("field 'arm_morph'"), std::string::npos) << bad.dump();
  }
  auto m = Manifest();
  m.erase("arm_morph");
  Write(m);
  EXPECT_NE(OpenError().find("missing field 'arm_morph'"), std::string::npos);
  m = Manifest();
  m["arm_morph"] = -16;
  Write(m);
  auto store = ReferenceStore::Open(f_.dir);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_EQ((*store)->arm_morph(), -16);
}

// The fixture's shards with an arm mask per entry on a w x h grid: entry (s, r) sets the cells
// x <= (s * 13 + r) % w of row r % h, so every mask differs.
std::vector<ShardData> WithMasks(std::vector<ShardData> shards, int w, int h) {
  for (size_t s = 0; s < shards.size(); ++s) {
    ShardData& d = shards[s];
    d.mask_width = w;
    d.mask_height = h;
    for (size_t r = 0; r < d.size(); ++r) {
      std::vector<uint64_t> m(ArmMaskWords(w, h), 0);
      const int y = int(r) % h, last = int(s * 13 + r) % w;
      for (int x = 0; x <= last; ++x)
        m[size_t(y) * ArmMaskWordsPerRow(w) + x / 64] |= uint64_t{1} << (x % 64);
      d.masks.insert(d.masks.end(), m.begin(), m.end());
    }
  }
  return shards;
}

TEST(Store, ArmMasksAreKeptPerEntryAndByAppend) {
  Fixture f = MakeStore(30, 2, 8, FeatureDtype::kF32);
  EXPECT_EQ((*ReferenceStore::Open(f.dir))->mask_width(), 0);
  EXPECT_TRUE((*ReferenceStore::Open(f.dir))->mask(Hit{0, 0, 0}).empty());
  const std::vector<ShardData> shards = WithMasks(f.shards, 70, 5);
  const std::string dir = f.dir + "-masks";
  ASSERT_TRUE(WriteStore(dir, "test-encoder/v1[]{}", f.episodes, shards, {}).ok());
  EXPECT_TRUE(PathExists(JoinPath(dir, "masks-00001.bin")));
  auto store = ReferenceStore::Open(dir);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_EQ((*store)->mask_width(), 70);
  EXPECT_EQ((*store)->mask_height(), 5);
  const size_t words = ArmMaskWords(70, 5);
  for (const Hit h : {Hit{0, 0, 0}, Hit{1, 29, 0}, Hit{1, 4, 0}}) {
    const absl::Span<const uint64_t> m = (*store)->mask(h);
    ASSERT_EQ(m.size(), words);
    EXPECT_TRUE(std::equal(m.begin(), m.end(), shards[h.shard].masks.begin() + h.row * words));
  }
  // An appended shard needs masks on the same grid, and keeps them.
  ShardData extra = shards[0];
  std::fill(extra.episode.begin(), extra.episode.end(), 10u);
  ShardData bare = extra;
  bare.mask_width = bare.mask_height = 0;
  bare.masks.clear();
  const absl::Status refused = AppendShard(dir, {{"new-ep", "reach", "canonical"}}, bare);
  EXPECT_NE(refused.message().find("arm masks of 0 x 0, the store 70 x 5"), std::string::npos)
      << refused;
  ASSERT_TRUE(AppendShard(dir, {{"new-ep", "reach", "canonical"}}, extra).ok());
  store = ReferenceStore::Open(dir);
  ASSERT_TRUE(store.ok()) << store.status();
  const absl::Span<const uint64_t> m = (*store)->mask(Hit{2, 3, 0});
  EXPECT_TRUE(std::equal(m.begin(), m.end(), extra.masks.begin() + 3 * words));
}

TEST(Store, WriteRefusesInconsistentArmMasks) {
  Fixture f = MakeStore(10, 2, 4, FeatureDtype::kF32);
  std::vector<ShardData> shards = WithMasks(f.shards, 16, 4);
  shards[1].mask_width = 8;  // the shards differ
  EXPECT_FALSE(WriteStore(f.dir + "-a", "e", f.episodes, shards, {}).ok());
  shards = WithMasks(f.shards, 16, 4);
  shards[0].masks.pop_back();  // one word short
  EXPECT_NE(WriteStore(f.dir + "-b", "e", f.episodes, shards, {}).message().find("arm masks"),
            std::string::npos);
  shards = WithMasks(f.shards, 16, 4);
  for (ShardData& d : shards) d.mask_width = kMaxArmMaskSize + 1;
  EXPECT_FALSE(WriteStore(f.dir + "-c", "e", f.episodes, shards, {}).ok());
  EXPECT_FALSE(PathExists(f.dir + "-a") || PathExists(f.dir + "-b") || PathExists(f.dir + "-c"));
}

TEST_F(CorruptStore, ArmMaskFilesAndFieldsAreValidated) {
  const std::string dir = f_.dir + "-masks";
  ASSERT_TRUE(WriteStore(dir, "e", f_.episodes, WithMasks(f_.shards, 20, 3), {}).ok());
  const nlohmann::json good = nlohmann::json::parse(*ReadFile(JoinPath(dir, "manifest.json")));
  const std::string masks1 = *ReadFile(JoinPath(dir, "masks-00001.bin"));
  auto open_error = [&](const nlohmann::json& man, bool checksums = true) {
    EXPECT_TRUE(WriteFileAtomic(JoinPath(dir, "manifest.json"), man.dump()).ok());
    auto s = ReferenceStore::Open(dir, checksums);
    EXPECT_FALSE(s.ok());
    return std::string(s.status().message());
  };
  for (const nlohmann::json& bad : {nlohmann::json(nullptr), nlohmann::json({{"width", 20}}),
                                    nlohmann::json({{"width", 0}, {"height", 3}}),
                                    nlohmann::json({{"width", 20}, {"height", "3"}})}) {
    auto m = good;
    m["arm_mask"] = bad;
    EXPECT_NE(open_error(m).find("field 'arm_mask' needs width and height"), std::string::npos)
        << bad.dump();
  }
  auto m = good;
  m["arm_mask"]["height"] = 4;
  EXPECT_NE(open_error(m).find("shards[0].masks: size does not match"), std::string::npos);
  m = good;
  m["shards"][1].erase("masks");
  EXPECT_NE(open_error(m).find("shards[1]: the store keeps arm masks, this shard none"),
            std::string::npos);
  m = good;
  m["shards"][0]["masks"]["file"] = "../masks-00000.bin";
  EXPECT_NE(open_error(m).find("file must be 'masks-00000.bin'"), std::string::npos);
  // A flipped bit fails the checksum; a truncated file its size; a missing one is named.
  std::string flipped = masks1;
  flipped[flipped.size() - 1] ^= 1;
  ASSERT_TRUE(WriteFileAtomic(JoinPath(dir, "masks-00001.bin"), flipped).ok());
  EXPECT_NE(open_error(good).find("masks-00001.bin' fails its sha256 check"), std::string::npos);
  ASSERT_TRUE(WriteFileAtomic(JoinPath(dir, "masks-00001.bin"), masks1.substr(8)).ok());
  EXPECT_NE(open_error(good, false).find("bytes, the manifest says"), std::string::npos);
  ASSERT_TRUE(RemoveAll(JoinPath(dir, "masks-00001.bin")).ok());
  EXPECT_NE(open_error(good).find("mask file"), std::string::npos);
  // A header that disagrees with the manifest (same size: another grid of as many words).
  std::string header = masks1;
  header[8] = 21;  // width 21 instead of 20: still one word a row
  ASSERT_TRUE(WriteFileAtomic(JoinPath(dir, "masks-00001.bin"), header).ok());
  EXPECT_NE(open_error(good, false).find("header does not match the manifest"), std::string::npos);
  // Whole again, it opens.
  ASSERT_TRUE(WriteFileAtomic(JoinPath(dir, "masks-00001.bin"), masks1).ok());
  ASSERT_TRUE(WriteFileAtomic(JoinPath(dir, "manifest.json"), good.dump()).ok());
  EXPECT_TRUE(ReferenceStore::Open(dir).ok());
}

TEST(Store, RefusesToOverwriteAndValidatesSearchArguments) {
  Fixture f = MakeStore(10, 1, 4, FeatureDtype::kF32);
  EXPECT_EQ(WriteStore(f.dir, "e", f.episodes, f.shards, {}).code(),
            absl::StatusCode::kAlreadyExists);
  auto store = ReferenceStore::Open(f.dir);
  std::vector<std::vector<Hit>> hits;
  const std::vector<float> q(4, 0.5f);
  EXPECT_FALSE((*store)->Search(q.data(), 1, 5000, {}, &hits).ok());
  EXPECT_FALSE((*store)->Search(q.data(), -1, 5, {}, &hits).ok());
  ShardData bad = f.shards[0];
  bad.episode[0] = 99;
  EXPECT_FALSE(WriteStore(f.dir + "2", "e", f.episodes, {bad}, {}).ok());
}

TEST(Store, PercentileBounds) {
  std::vector<float> states;
  for (int i = 0; i <= 100; ++i) states.insert(states.end(), {float(i), 1.f, -float(i), 0.5f});
  const StateBounds b = PercentileBounds(states);
  EXPECT_FLOAT_EQ(b.lo[0], 1.f);
  EXPECT_FLOAT_EQ(b.hi[0], 99.f);
  EXPECT_FLOAT_EQ(b.lo[2], -99.f);
  EXPECT_GT(b.hi[1], b.lo[1]);  // constant dimension still gets a positive range
}

TEST(Encoder, DeterministicNormalisedAndIdentified) {
  Image img(224, 224, 3);
  for (int y = 60; y < 160; ++y) {
    for (int x = 100; x < 130; ++x) std::fill_n(img.row(y) + 3 * x, 3, uint8_t(200));
  }
  // Learned encoders find their weights under the repository's models/.
  ::setenv("VICX_ENCODER_PATH", VICX_SOURCE_DIR "/models", 1);
  for (const std::string& name : EncoderNames()) {
    auto enc = MakeEncoder(name);
    ASSERT_TRUE(enc.ok()) << name << ": " << enc.status();
    ImageFeatures a, b;
    ASSERT_TRUE((*enc)->Encode(img, &a).ok());
    ASSERT_TRUE((*enc)->Encode(img, &b).ok());
    EXPECT_EQ(a.global, b.global) << name;
    EXPECT_EQ(a.patches, b.patches) << name;
    EXPECT_EQ(int(a.global.size()), (*enc)->global_dim());
    EXPECT_EQ(a.patches.size(), size_t((*enc)->grid_h()) * (*enc)->grid_w() * (*enc)->patch_dim());
    double norm = 0;
    for (float v : a.global) norm += double(v) * v;
    EXPECT_NEAR(norm, 1.0, 1e-4) << name;
    // Same arm, shifted: still similar, but less than identical; an empty frame is not similar.
    Image shifted(224, 224, 3);
    for (int y = 60; y < 160; ++y) {
      for (int x = 112; x < 142; ++x) std::fill_n(shifted.row(y) + 3 * x, 3, uint8_t(200));
    }
    ImageFeatures c;
    ASSERT_TRUE((*enc)->Encode(shifted, &c).ok());
    double dot = 0;
    for (size_t i = 0; i < a.global.size(); ++i) dot += double(a.global[i]) * c.global[i];
    EXPECT_LT(dot, 0.999) << name;
    EXPECT_GT(dot, 0.0) << name;
    // The recorded identity reproduces the encoder; a changed one is refused.
    const std::string id = (*enc)->id().ToString();
    EXPECT_TRUE(MakeEncoderFor(id).ok());
    auto mismatch = MakeEncoderFor(name + "/v99[other]{}");
    ASSERT_FALSE(mismatch.ok());
    EXPECT_NE(mismatch.status().message().find("encoder mismatch"), absl::string_view::npos);
  }
  ::unsetenv("VICX_ENCODER_PATH");
  EXPECT_FALSE(MakeEncoder("dinov2").ok());  // not faked
  EXPECT_FALSE(MakeEncoderFor("dinov2/v1[]{}").ok());
  ImageFeatures f;
  EXPECT_FALSE((*MakeEncoder("silhouette"))->Encode(Image(2, 2, 3), &f).ok());
}

TEST(Encoder, SilhouetteMaskCountsTheDarkArmTheFrameLoses) {
  // An arm whose upper half is lit and lower half nearly black, on the black background.
  Image arm(224, 224, 3), mask(224, 224, 1);
  for (int y = 60; y < 160; ++y) {
    for (int x = 100; x < 130; ++x) {
      std::fill_n(arm.row(y) + 3 * x, 3, uint8_t(y < 110 ? 200 : 10));
      mask.row(y)[x] = 255;
    }
  }
  auto plain = MakeEncoder("silhouette"), masked = MakeEncoder("silhouette-mask");
  ASSERT_TRUE(plain.ok() && masked.ok());
  EXPECT_FALSE((*plain)->reads_mask());
  EXPECT_TRUE((*masked)->reads_mask());
  EXPECT_NE((*plain)->id().ToString(), (*masked)->id().ToString());  // stores never mix them
  ImageFeatures from_frame, from_mask, fallback, whole;
  ASSERT_TRUE((*plain)->Encode(arm, &from_frame).ok());
  ASSERT_TRUE((*masked)->Encode(mask, &from_mask).ok());
  ASSERT_TRUE((*masked)->Encode(arm, &fallback).ok());
  // Without a mask it reads the frame as silhouette does; with one, the whole arm.
  EXPECT_EQ(fallback.global, from_frame.global);
  EXPECT_NE(from_mask.global, from_frame.global);
  Image lit(224, 224, 3);
  for (int y = 60; y < 160; ++y) {
    for (int x = 100; x < 130; ++x) std::fill_n(lit.row(y) + 3 * x, 3, uint8_t(200));
  }
  ASSERT_TRUE((*plain)->Encode(lit, &whole).ok());
  for (size_t i = 0; i < whole.global.size(); ++i) {
    EXPECT_NEAR(from_mask.global[i], whole.global[i], 1e-6f) << i;
  }
  float covered = 0, lit_covered = 0;
  for (float v : from_mask.patches) covered += v;
  for (float v : from_frame.patches) lit_covered += v;
  EXPECT_NEAR(lit_covered / covered, 0.5f, 0.02f);  // the frame alone sees half the arm
}

}  // namespace
}  // namespace vicx
