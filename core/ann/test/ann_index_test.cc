// Tests of AnnIndex against the store's exact search: equality (flat), recall (HNSW), filters,
// and the saved-index file (round trip, refusal of another store, damaged files).
#include "core/ann/ann_index.h"

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "core/base/file_util.h"
#include "core/testing/test_tmp.h"

namespace vicx {
namespace {

void Normalise(float* v, int d) {
  double n = 0;
  for (int i = 0; i < d; ++i) n += double(v[i]) * v[i];
  const float inv = float(1.0 / std::sqrt(std::max(n, 1e-30)));
  for (int i = 0; i < d; ++i) v[i] *= inv;
}

std::vector<float> RandomUnit(int n, int d, std::mt19937& g) {
  std::normal_distribution<float> nd;
  std::vector<float> x(size_t(n) * size_t(d));
  for (auto& v : x) v = nd(g);
  for (int i = 0; i < n; ++i) Normalise(x.data() + size_t(i) * size_t(d), d);
  return x;
}

// A store of random unit features: `shard_sizes` rows spread over `episodes` episodes whose
// tasks alternate "reach" / "push" and embodiments "canonical" / "long".
std::unique_ptr<ReferenceStore> MakeStore(const std::string& dir, std::vector<int> shard_sizes,
                                          int dim, int episodes, uint32_t seed,
                                          const std::string& encoder = "test-enc") {
  std::mt19937 g(seed);
  std::vector<StoreEpisode> eps;
  for (int e = 0; e < episodes; ++e) {
    eps.push_back(
        {"ep" + std::to_string(e), e % 2 ? "push" : "reach", e % 3 ? "canonical" : "long"});
  }
  std::vector<ShardData> shards;
  uint32_t frame = 0;
  for (int n : shard_sizes) {
    ShardData s;
    s.dim = dim;
    s.features = RandomUnit(n, dim, g);
    for (int i = 0; i < n; ++i) {
      s.states.insert(s.states.end(), {0.1f * float(i % 7), 0.5f, 0.2f, 1.0f});
      s.episode.push_back(uint32_t(g() % uint32_t(episodes)));
      s.frame.push_back(frame++);
    }
    shards.push_back(std::move(s));
  }
  const absl::Status st = WriteStore(dir, encoder, eps, shards, {});
  EXPECT_TRUE(st.ok()) << st;
  auto store = ReferenceStore::Open(dir);
  EXPECT_TRUE(store.ok()) << store.status();
  return store.ok() ? std::move(*store) : nullptr;
}

std::unique_ptr<AnnIndex> MustBuild(const ReferenceStore& store, const std::string& kind,
                                    int ef_search = 64) {
  AnnOptions o;
  o.kind = kind;
  o.ef_search = ef_search;
  auto idx = AnnIndex::Build(store, o);
  EXPECT_TRUE(idx.ok()) << idx.status();
  return idx.ok() ? std::move(*idx) : nullptr;
}

void ExpectSameHits(const std::vector<std::vector<Hit>>& got,
                    const std::vector<std::vector<Hit>>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t q = 0; q < got.size(); ++q) {
    ASSERT_EQ(got[q].size(), want[q].size()) << "query " << q;
    for (size_t j = 0; j < got[q].size(); ++j) {
      EXPECT_EQ(got[q][j].shard, want[q][j].shard) << "query " << q << " rank " << j;
      EXPECT_EQ(got[q][j].row, want[q][j].row) << "query " << q << " rank " << j;
      EXPECT_NEAR(got[q][j].score, want[q][j].score, 1e-5) << "query " << q << " rank " << j;
    }
  }
}

double RecallAt(const std::vector<std::vector<Hit>>& got,
                const std::vector<std::vector<Hit>>& want) {
  double found = 0, total = 0;
  for (size_t q = 0; q < want.size(); ++q) {
    std::set<std::pair<uint32_t, uint32_t>> truth;
    for (const Hit& h : want[q]) truth.insert({h.shard, h.row});
    for (const Hit& h : got[q]) found += truth.count({h.shard, h.row});
    total += double(want[q].size());
  }
  return total > 0 ? found / total : 1.0;
}

TEST(AnnIndex, FlatEqualsExactSearch) {
  const std::string dir = testing::ScratchDir();
  auto store = MakeStore(JoinPath(dir, "store"), {700, 1, 1300}, 32, 12, 1);
  ASSERT_TRUE(store);
  auto flat = MustBuild(*store, "flat");
  ASSERT_TRUE(flat);
  EXPECT_EQ(flat->size(), 2001);
  std::mt19937 g(7);
  // 30 queries take FAISS's BLAS path, 3 its per-query path; both must agree with the store.
  for (int nq : {30, 3}) {
    const auto q = RandomUnit(nq, 32, g);
    std::vector<std::vector<Hit>> got, want;
    ASSERT_TRUE(flat->Search(q.data(), nq, 10, {}, &got).ok());
    ASSERT_TRUE(store->Search(q.data(), nq, 10, {}, &want).ok());
    ExpectSameHits(got, want);
  }
}

TEST(AnnIndex, HnswRecallAt5) {
  // Random vectors in 48 dimensions are a hard case for a graph index: efSearch must matter.
  const int d = 48;
  const std::string dir = testing::ScratchDir();
  auto store = MakeStore(JoinPath(dir, "store"), {2500, 2500}, d, 20, 2);
  ASSERT_TRUE(store);
  auto hnsw = MustBuild(*store, "hnsw", 64);
  ASSERT_TRUE(hnsw);
  std::mt19937 g(8);
  const int nq = 200;
  const auto q = RandomUnit(nq, d, g);
  std::vector<std::vector<Hit>> got, want;
  ASSERT_TRUE(store->Search(q.data(), nq, 5, {}, &want).ok());
  hnsw->set_ef_search(5);
  ASSERT_TRUE(hnsw->Search(q.data(), nq, 5, {}, &got).ok());
  const double narrow = RecallAt(got, want);
  hnsw->set_ef_search(64);
  ASSERT_TRUE(hnsw->Search(q.data(), nq, 5, {}, &got).ok());
  const double recall = RecallAt(got, want);
  EXPECT_GE(recall, 0.95);
  EXPECT_LT(narrow, recall) << "efSearch has no effect";
  // Scores are inner products, as in the exact search.
  std::vector<float> f(d);
  for (int qi = 0; qi < 5; ++qi) {
    ASSERT_EQ(got[size_t(qi)].size(), 5u);
    for (const Hit& h : got[size_t(qi)]) {
      store->feature(h, f.data());
      float ip = 0;
      for (int i = 0; i < d; ++i) ip += f[size_t(i)] * q[size_t(qi) * d + size_t(i)];
      EXPECT_NEAR(h.score, ip, 1e-5);
    }
  }
  std::printf("HNSW recall@5 on 5000 x %d: %.3f at efSearch 5, %.3f at efSearch 64\n", d, narrow,
              recall);
}

TEST(AnnIndex, FiltersAreHonoured) {
  const std::string dir = testing::ScratchDir();
  auto store = MakeStore(JoinPath(dir, "store"), {900, 900}, 16, 10, 3);
  ASSERT_TRUE(store);
  std::mt19937 g(9);
  const int nq = 25;
  const auto q = RandomUnit(nq, 16, g);
  // A filter that keeps under half the entries and one that keeps most (the training case:
  // exclude the query's own episode) take different paths when the bitmap is built.
  SearchFilter narrow;
  narrow.exclude_episodes = {"ep1", "ep4", "ep6"};
  narrow.tasks = {"reach"};  // even episodes only
  SearchFilter own_episode;
  own_episode.exclude_episodes = {"ep3"};
  for (const SearchFilter& filter : {narrow, own_episode}) {
    for (const std::string kind : {"flat", "hnsw"}) {
      auto idx = MustBuild(*store, kind);
      ASSERT_TRUE(idx);
      std::vector<std::vector<Hit>> got, want;
      ASSERT_TRUE(idx->Search(q.data(), nq, 8, filter, &got).ok());
      ASSERT_TRUE(store->Search(q.data(), nq, 8, filter, &want).ok());
      for (const auto& hits : got) {
        EXPECT_EQ(hits.size(), 8u) << kind;
        for (const Hit& h : hits) {
          const StoreEpisode& e = store->episode(h);
          for (const std::string& x : filter.exclude_episodes) {
            EXPECT_NE(e.id, x) << kind;
          }
          if (!filter.tasks.empty()) {
            EXPECT_EQ(e.task, "reach") << kind;
          }
        }
      }
      if (kind == "flat") {
        ExpectSameHits(got, want);
      } else {
        EXPECT_GE(RecallAt(got, want), 0.9);
      }
    }
  }
}

TEST(AnnIndex, ConcurrentSearchesAgree) {
  const std::string dir = testing::ScratchDir();
  auto store = MakeStore(JoinPath(dir, "store"), {1500}, 16, 6, 12);
  ASSERT_TRUE(store);
  auto idx = MustBuild(*store, "hnsw");
  ASSERT_TRUE(idx);
  std::mt19937 g(13);
  const auto q = RandomUnit(50, 16, g);
  SearchFilter filter;
  filter.exclude_episodes = {"ep2"};
  std::vector<std::vector<Hit>> want;
  ASSERT_TRUE(idx->Search(q.data(), 50, 5, filter, &want).ok());
  std::vector<std::vector<std::vector<Hit>>> got(4);
  std::vector<std::thread> pool;
  for (int t = 0; t < 4; ++t) {
    pool.emplace_back([&, t] { (void)idx->Search(q.data(), 50, 5, filter, &got[size_t(t)]); });
  }
  for (auto& th : pool) th.join();
  for (const auto& r : got) ExpectSameHits(r, want);
}

TEST(AnnIndex, SelectiveFilterFallsBackToExact) {
  // One allowed episode with only a few rows: the index must return exactly those rows (fewer
  // than k), as the exact search does, whatever its graph search found.
  const std::string dir = testing::ScratchDir();
  std::mt19937 g(10);
  std::vector<StoreEpisode> eps = {{"big", "reach", "canonical"}, {"tiny", "reach", "long"}};
  ShardData s;
  s.dim = 16;
  const int n = 3000;
  s.features = RandomUnit(n, 16, g);
  for (int i = 0; i < n; ++i) {
    s.states.insert(s.states.end(), {0, 0, 0, 1});
    s.episode.push_back(i % 1000 == 999 ? 1 : 0);  // rows 999, 1999, 2999
    s.frame.push_back(uint32_t(i));
  }
  ASSERT_TRUE(WriteStore(JoinPath(dir, "store"), "enc", eps, {s}, {}).ok());
  auto store = ReferenceStore::Open(JoinPath(dir, "store"));
  ASSERT_TRUE(store.ok());
  SearchFilter filter;
  filter.embodiments = {"long"};
  const auto q = RandomUnit(10, 16, g);
  for (const std::string kind : {"flat", "hnsw"}) {
    auto idx = MustBuild(**store, kind, 16);
    ASSERT_TRUE(idx);
    std::vector<std::vector<Hit>> got, want;
    ASSERT_TRUE(idx->Search(q.data(), 10, 5, filter, &got).ok());
    ASSERT_TRUE((*store)->Search(q.data(), 10, 5, filter, &want).ok());
    ExpectSameHits(got, want);
    EXPECT_EQ(got[0].size(), 3u);
  }
  // A filter that allows nothing gives empty results, not an error.
  filter.embodiments = {"none"};
  auto idx = MustBuild(**store, "hnsw");
  std::vector<std::vector<Hit>> got;
  ASSERT_TRUE(idx->Search(q.data(), 10, 5, filter, &got).ok());
  for (const auto& h : got) EXPECT_TRUE(h.empty());
}

TEST(AnnIndex, SaveLoadRoundTrip) {
  const std::string dir = testing::ScratchDir();
  auto store = MakeStore(JoinPath(dir, "store"), {1000, 500}, 24, 8, 4);
  ASSERT_TRUE(store);
  std::mt19937 g(11);
  const auto q = RandomUnit(25, 24, g);
  for (const std::string kind : {"flat", "hnsw"}) {
    auto idx = MustBuild(*store, kind, 48);
    ASSERT_TRUE(idx);
    const std::string path = JoinPath(dir, kind + ".ann");
    ASSERT_TRUE(idx->Save(path).ok());
    ASSERT_TRUE(idx->Save(path).ok()) << "overwriting an index must work";
    AnnOptions o;
    o.ef_search = 48;
    auto loaded = AnnIndex::Load(path, *store, o);
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    EXPECT_EQ((*loaded)->kind(), kind);
    EXPECT_EQ((*loaded)->size(), 1500);
    std::vector<std::vector<Hit>> before, after;
    ASSERT_TRUE(idx->Search(q.data(), 25, 6, {}, &before).ok());
    ASSERT_TRUE((*loaded)->Search(q.data(), 25, 6, {}, &after).ok());
    ExpectSameHits(after, before);
  }
  // No temporary files are left beside the index.
  std::set<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) names.insert(e.path().filename());
  EXPECT_EQ(names, (std::set<std::string>{"store", "flat.ann", "hnsw.ann"}));
}

TEST(AnnIndex, LoadRefusesAnotherStore) {
  const std::string dir = testing::ScratchDir();
  auto store = MakeStore(JoinPath(dir, "a"), {600}, 16, 4, 5, "enc-a");
  auto bigger = MakeStore(JoinPath(dir, "b"), {601}, 16, 4, 5, "enc-a");
  auto other_enc = MakeStore(JoinPath(dir, "c"), {600}, 16, 4, 5, "enc-c");
  auto resharded = MakeStore(JoinPath(dir, "d"), {300, 300}, 16, 4, 5, "enc-a");
  auto other_features = MakeStore(JoinPath(dir, "e"), {600}, 16, 4, 99, "enc-a");
  ASSERT_TRUE(store && bigger && other_enc && resharded && other_features);
  auto idx = MustBuild(*store, "hnsw");
  ASSERT_TRUE(idx);
  const std::string path = JoinPath(dir, "a.ann");
  ASSERT_TRUE(idx->Save(path).ok());
  for (const ReferenceStore* s :
       {bigger.get(), other_enc.get(), resharded.get(), other_features.get()}) {
    auto loaded = AnnIndex::Load(path, *s);
    ASSERT_FALSE(loaded.ok());
    EXPECT_EQ(loaded.status().code(), absl::StatusCode::kFailedPrecondition);
    EXPECT_NE(loaded.status().message().find("rebuild the index"), std::string::npos)
        << loaded.status();
  }
  EXPECT_TRUE(AnnIndex::Load(path, *store).ok());
}

TEST(AnnIndex, DamagedOrMissingFilesAreErrors) {
  const std::string dir = testing::ScratchDir();
  auto store = MakeStore(JoinPath(dir, "s"), {400}, 16, 4, 6);
  ASSERT_TRUE(store);
  EXPECT_EQ(AnnIndex::Load(JoinPath(dir, "missing.ann"), *store).status().code(),
            absl::StatusCode::kNotFound);
  ASSERT_TRUE(WriteFileAtomic(JoinPath(dir, "junk.ann"), "not an index at all").ok());
  EXPECT_EQ(AnnIndex::Load(JoinPath(dir, "junk.ann"), *store).status().code(),
            absl::StatusCode::kDataLoss);
  // A valid header followed by a truncated FAISS body: FAISS throws, Load returns an error.
  auto idx = MustBuild(*store, "hnsw");
  ASSERT_TRUE(idx);
  const std::string path = JoinPath(dir, "x.ann");
  ASSERT_TRUE(idx->Save(path).ok());
  auto bytes = ReadFile(path);
  ASSERT_TRUE(bytes.ok());
  ASSERT_TRUE(WriteFileAtomic(path, bytes->substr(0, bytes->size() / 2)).ok());
  auto loaded = AnnIndex::Load(path, *store);
  EXPECT_FALSE(loaded.ok());
  EXPECT_NE(loaded.status().message().find("FAISS"), std::string::npos) << loaded.status();
  // Saving into a directory that does not exist is an error, not an exception.
  EXPECT_FALSE(idx->Save(JoinPath(dir, "no/such/dir/x.ann")).ok());
}

TEST(AnnIndex, BadArgumentsAndThreads) {
  const std::string dir = testing::ScratchDir();
  auto store = MakeStore(JoinPath(dir, "s"), {200}, 8, 2, 7);
  ASSERT_TRUE(store);
  AnnOptions o;
  o.kind = "ivf";
  auto bad = AnnIndex::Build(*store, o);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("flat, hnsw"), std::string::npos);
  auto idx = MustBuild(*store, "flat");
  ASSERT_TRUE(idx);
  std::vector<float> q(8, 0.f);
  q[0] = 1;
  std::vector<std::vector<Hit>> out;
  EXPECT_FALSE(idx->Search(q.data(), 1, 1025, {}, &out).ok());
  EXPECT_FALSE(idx->Search(q.data(), -1, 5, {}, &out).ok());
  ASSERT_TRUE(idx->Search(q.data(), 1, 0, {}, &out).ok());
  EXPECT_TRUE(out[0].empty());
  // k larger than the store: every entry, once.
  ASSERT_TRUE(idx->Search(q.data(), 1, 500, {}, &out).ok());
  EXPECT_EQ(out[0].size(), 200u);
  // The caller's OpenMP setting survives a search run with another thread count.
  omp_set_num_threads(3);
  idx->set_threads(1);
  ASSERT_TRUE(idx->Search(q.data(), 1, 5, {}, &out).ok());
  EXPECT_EQ(omp_get_max_threads(), 3);
}

}  // namespace
}  // namespace vicx
