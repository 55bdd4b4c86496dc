// Retrieval speed benchmark: the store's exact search against FAISS IndexFlatIP and HNSW, at
// the store's size and at N times it, with recall@k of the approximate backends. Prints
// Markdown tables.
//
//   retrieval_speed_bench --store DIR [--replicate 10] [--reps 30] [--ef-search 16,32,64,128]
//   retrieval_speed_bench --make-synthetic DIR [--synthetic-entries 80000] [--synthetic-dim 256]
//
// The Nx store is the real one plus N-1 copies of its features with tiny deterministic noise
// (1e-3 Gaussian per dimension, renormalised), written under --tmp-dir and removed at the end;
// it stands in for a reference pool N times larger. Queries are stored features of random
// entries plus --query-noise, unfiltered. Every backend is timed in the same run on the same
// queries, so the ratios are the comparison; absolute numbers move with machine load.
// Each copy sits next to its original, and episodes are chains of similar frames; with FAISS's
// default efConstruction 40 the HNSW graph over such near-duplicate chains has dead ends, and
// recall stops rising with efSearch. So HNSW is built once per --ef-construction value (default
// 40 and 200). Builds take about 1 minute per 200k entries at efConstruction 200 here:
// --index-cache DIR keeps built indexes between runs, --skip-hnsw-nx leaves HNSW out at Nx.
#include <dlfcn.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "core/ann/ann_index.h"
#include "core/base/file_util.h"
#include "core/base/flags.h"
#include "core/base/rng.h"
#include "core/data/store.h"

using namespace vicx;
using Clock = std::chrono::steady_clock;

namespace {

constexpr int kBatch = 25;

double Seconds(const std::function<void()>& f) {
  const auto t0 = Clock::now();
  f();
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t rank = size_t(std::ceil(p * double(v.size())));
  return v[std::min(v.size() - 1, rank == 0 ? 0 : rank - 1)];
}

// Standard normal from the project's portable generator (Box-Muller), so the replicated store
// and the queries are the same on every machine.
double Gauss(Rng& rng) {
  const double u1 = std::max(rng.Uniform(), 1e-300), u2 = rng.Uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

void AddNoiseAndNormalise(float* v, int d, double sigma, Rng& rng) {
  double n = 0;
  for (int i = 0; i < d; ++i) {
    v[i] += float(sigma * Gauss(rng));
    n += double(v[i]) * v[i];
  }
  const float inv = float(1.0 / std::sqrt(std::max(n, 1e-30)));
  for (int i = 0; i < d; ++i) v[i] *= inv;
}

std::vector<ShardData> ReadShards(const ReferenceStore& s) {
  std::vector<ShardData> out;
  for (int si = 0; si < s.num_shards(); ++si) {
    ShardData d;
    d.dim = s.dim();
    const auto n = uint32_t(s.shard_size(si));
    d.features.resize(size_t(n) * size_t(s.dim()));
    for (uint32_t r = 0; r < n; ++r) {
      const Hit h{uint32_t(si), r, 0};
      s.feature(h, d.features.data() + size_t(r) * size_t(s.dim()));
      const RobotState st = s.state(h);
      d.states.insert(d.states.end(), {st[0], st[1], st[2], st[3]});
      d.episode.push_back(uint32_t(&s.episode(h) - s.episodes().data()));
      d.frame.push_back(s.frame(h));
    }
    out.push_back(std::move(d));
  }
  return out;
}

// The Nx store: copy 0 is the store itself, copies 1..N-1 carry the noise. Shards are kept per
// copy so the exact search still has shards to spread over threads.
absl::Status WriteReplicated(const ReferenceStore& s, int copies, double sigma, uint64_t seed,
                             const std::string& dir) {
  const std::vector<ShardData> base = ReadShards(s);
  std::vector<ShardData> shards;
  for (int c = 0; c < copies; ++c) {
    for (size_t si = 0; si < base.size(); ++si) {
      ShardData d = base[si];
      if (c > 0) {
        Rng rng(seed * 1000003u + uint64_t(c) * 7919u + si);
        for (size_t r = 0; r < d.size(); ++r) {
          AddNoiseAndNormalise(d.features.data() + r * size_t(d.dim), d.dim, sigma, rng);
        }
      }
      shards.push_back(std::move(d));
    }
  }
  StoreWriteOptions o;
  o.dtype = s.dtype();
  return WriteStore(dir, s.encoder_id(), s.episodes(), shards, o);
}

// A synthetic store shaped like real reference data: episodes are smooth random walks on the
// unit sphere around one of a few task centres, so neighbours are mostly adjacent frames.
absl::Status MakeSynthetic(const std::string& dir, int64_t entries, int dim, int episodes,
                           uint64_t seed) {
  Rng rng(seed);
  const int tasks = 4;
  std::vector<std::vector<float>> centre(tasks, std::vector<float>(size_t(dim)));
  for (auto& c : centre) {
    for (auto& v : c) v = float(Gauss(rng));
    AddNoiseAndNormalise(c.data(), dim, 0, rng);
  }
  std::vector<StoreEpisode> eps;
  for (int e = 0; e < episodes; ++e) {
    eps.push_back(
        {"synthetic-" + std::to_string(e), "task" + std::to_string(e % tasks), "canonical"});
  }
  const int64_t per_ep = std::max<int64_t>(1, entries / episodes);
  const int64_t per_shard = 20000;
  std::vector<ShardData> shards;
  std::vector<float> f(static_cast<size_t>(dim));
  for (int64_t i = 0; i < entries; ++i) {
    if (i % per_shard == 0) {
      shards.emplace_back();
      shards.back().dim = dim;
    }
    const int64_t e = std::min<int64_t>(i / per_ep, episodes - 1);
    const int64_t t = i - e * per_ep;
    if (t == 0) {  // a new episode starts near its task centre
      f = centre[size_t(e % tasks)];
      AddNoiseAndNormalise(f.data(), dim, 0.1, rng);
    } else {
      AddNoiseAndNormalise(f.data(), dim, 0.01, rng);
    }
    ShardData& s = shards.back();
    s.features.insert(s.features.end(), f.begin(), f.end());
    s.states.insert(s.states.end(), {float(t) * 1e-3f, 0.5f, 0.2f, 1.0f});
    s.episode.push_back(uint32_t(e));
    s.frame.push_back(uint32_t(t));
  }
  return WriteStore(dir, "synthetic", eps, shards, {});
}

struct Row {
  std::string entries, backend, threads, build;
  double batch_p50 = NAN, batch_p99 = NAN, single_p50 = NAN, single_p99 = NAN, recall = NAN;
  int ef = 0, efc = 0;  // HNSW rows only
};

using SearchFn = std::function<absl::Status(const float*, int, std::vector<std::vector<Hit>>*)>;

struct Queries {
  int dim = 0;
  std::vector<float> pool;  // [count x dim]
  int count = 0;
  const float* at(int i) const { return pool.data() + size_t(i) * size_t(dim); }
};

Queries MakeQueries(const ReferenceStore& s, int count, double noise, uint64_t seed) {
  Queries q;
  q.dim = s.dim();
  q.count = count;
  q.pool.resize(size_t(count) * size_t(q.dim));
  Rng rng(seed);
  for (int i = 0; i < count; ++i) {
    const auto global = int64_t(rng.Uniform() * double(s.size()));
    int64_t row = std::min<int64_t>(global, s.size() - 1);
    uint32_t shard = 0;
    while (row >= s.shard_size(int(shard))) row -= s.shard_size(int(shard++));
    float* v = q.pool.data() + size_t(i) * size_t(q.dim);
    s.feature({shard, uint32_t(row), 0}, v);
    AddNoiseAndNormalise(v, q.dim, noise, rng);
  }
  return q;
}

// Batch and single-query latency over the first reps*25 (batches) and next reps (singles)
// queries of the pool, after one untimed batch to fault pages in.
bool Time(const SearchFn& fn, const Queries& q, int reps, Row* row) {
  std::vector<std::vector<Hit>> out;
  if (auto st = fn(q.at(0), kBatch, &out); !st.ok()) {
    std::fprintf(stderr, "%s: %s\n", row->backend.c_str(), std::string(st.message()).c_str());
    return false;
  }
  std::vector<double> batch, single;
  for (int r = 0; r < reps; ++r) {
    batch.push_back(1e3 * Seconds([&] { (void)fn(q.at(r * kBatch), kBatch, &out); }));
  }
  for (int r = 0; r < reps; ++r) {
    single.push_back(1e3 * Seconds([&] { (void)fn(q.at(reps * kBatch + r), 1, &out); }));
  }
  row->batch_p50 = Percentile(batch, 0.5);
  row->batch_p99 = Percentile(batch, 0.99);
  row->single_p50 = Percentile(single, 0.5);
  row->single_p99 = Percentile(single, 0.99);
  return true;
}

// Share of the exact top-k found. With tie_eps > 0 a returned hit also counts when it scores
// within tie_eps of the exact k-th score: near-duplicate frames (the arm at rest, replicated
// pools) make "which of the ties" arbitrary, and such a hit is as good a reference.
double g_tie_eps = 0;

double Recall(const SearchFn& fn, const Queries& q, const std::vector<std::vector<Hit>>& truth) {
  double found = 0, total = 0;
  std::vector<std::vector<Hit>> got;
  for (int i = 0; i < q.count; i += kBatch) {
    const int n = std::min(kBatch, q.count - i);
    if (!fn(q.at(i), n, &got).ok()) return NAN;
    for (int j = 0; j < n; ++j) {
      std::set<std::pair<uint32_t, uint32_t>> t;
      for (const Hit& h : truth[size_t(i + j)]) t.insert({h.shard, h.row});
      const auto& tr = truth[size_t(i + j)];
      const float kth = tr.empty() ? 0.f : tr.back().score;
      for (const Hit& h : got[size_t(j)]) {
        found +=
            (t.count({h.shard, h.row}) || (g_tie_eps > 0 && h.score >= kth - g_tie_eps)) ? 1 : 0;
      }
      total += double(truth[size_t(i + j)].size());
    }
  }
  return total > 0 ? found / total : NAN;
}

std::string WithCommas(int64_t n) {
  const std::string digits = std::to_string(n);
  std::string out;
  for (size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return out;
}

std::string Ms(double v) {
  if (std::isnan(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, v < 10 ? "%.2f" : "%.1f", v);
  return b;
}

struct Config {
  int reps, k, recall_queries;
  double query_noise;
  uint64_t seed;
  std::vector<int> ef_search, ef_construction;
  AnnOptions ann;
  std::string index_cache;
};

// All backends at one store size; appends rows.
bool BenchSize(const ReferenceStore& store, const std::string& label, bool with_hnsw,
               const Config& c, std::vector<Row>* rows) {
  const std::string entries = WithCommas(store.size());
  std::fprintf(stderr, "[%s] %s entries: queries and exact ground truth\n", label.c_str(),
               entries.c_str());
  const Queries timing = MakeQueries(store, c.reps * (kBatch + 1) + kBatch, c.query_noise, c.seed);
  const Queries recall_q = MakeQueries(store, c.recall_queries, c.query_noise, c.seed + 1);
  std::vector<std::vector<Hit>> truth;
  if (auto st = store.Search(recall_q.pool.data(), recall_q.count, c.k, {}, &truth, 2); !st.ok()) {
    std::fprintf(stderr, "exact: %s\n", std::string(st.message()).c_str());
    return false;
  }
  for (int threads : {1, 2}) {
    Row r{entries, "exact (store scan + top-k)", std::to_string(threads), "-"};
    const SearchFn fn = [&, threads](const float* q, int nq, std::vector<std::vector<Hit>>* out) {
      return store.Search(q, nq, c.k, {}, out, threads);
    };
    std::fprintf(stderr, "[%s] exact, %d threads\n", label.c_str(), threads);
    if (!Time(fn, timing, c.reps, &r)) return false;
    r.recall = 1.0;
    rows->push_back(r);
  }
  {
    std::fprintf(stderr, "[%s] FAISS IndexFlatIP\n", label.c_str());
    AnnOptions o = c.ann;
    o.kind = "flat";
    std::unique_ptr<AnnIndex> flat;
    const double build = Seconds([&] {
      auto b = AnnIndex::Build(store, o);
      if (b.ok())
        flat = std::move(*b);
      else
        std::fprintf(stderr, "flat build: %s\n", std::string(b.status().message()).c_str());
    });
    if (!flat) return false;
    Row r{entries, "FAISS IndexFlatIP", std::to_string(o.threads), Ms(build) + " s"};
    const SearchFn fn = [&](const float* q, int nq, std::vector<std::vector<Hit>>* out) {
      return flat->Search(q, nq, c.k, {}, out);
    };
    if (!Time(fn, timing, c.reps, &r)) return false;
    r.recall = Recall(fn, recall_q, truth);
    rows->push_back(r);
  }
  if (!with_hnsw) return true;
  for (int efc : c.ef_construction) {
    AnnOptions o = c.ann;
    o.kind = "hnsw";
    o.ef_construction = efc;
    std::unique_ptr<AnnIndex> hnsw;
    std::string build_text;
    const std::string cache =
        c.index_cache.empty()
            ? ""
            : JoinPath(c.index_cache, "hnsw-M" + std::to_string(o.hnsw_m) + "-efc" +
                                          std::to_string(efc) + "-" + label + ".ann");
    if (!cache.empty() && PathExists(cache)) {
      const double load = Seconds([&] {
        auto l = AnnIndex::Load(cache, store, o);
        if (l.ok()) {
          hnsw = std::move(*l);
        } else {
          std::fprintf(stderr, "%s: %s (rebuilding)\n", cache.c_str(),
                       std::string(l.status().message()).c_str());
        }
      });
      if (hnsw) build_text = "loaded in " + Ms(load) + " s";
    }
    if (!hnsw) {
      std::fprintf(stderr, "[%s] FAISS HNSW build (M %d, efConstruction %d, %d threads)\n",
                   label.c_str(), o.hnsw_m, efc, o.build_threads);
      const double build = Seconds([&] {
        auto b = AnnIndex::Build(store, o);
        if (b.ok()) {
          hnsw = std::move(*b);
        } else {
          std::fprintf(stderr, "hnsw build: %s\n", std::string(b.status().message()).c_str());
        }
      });
      if (!hnsw) return false;
      build_text = Ms(build) + " s";
      if (!cache.empty()) {
        (void)MakeDirs(c.index_cache);
        if (auto st = hnsw->Save(cache); !st.ok()) {
          std::fprintf(stderr, "save %s: %s\n", cache.c_str(), std::string(st.message()).c_str());
        }
      }
    }
    for (int ef : c.ef_search) {
      std::fprintf(stderr, "[%s] FAISS HNSW efConstruction %d, efSearch %d\n", label.c_str(), efc,
                   ef);
      hnsw->set_ef_search(ef);
      Row r{entries,
            "FAISS HNSW M" + std::to_string(o.hnsw_m) + " efC" + std::to_string(efc) +
                " efSearch " + std::to_string(ef),
            std::to_string(o.threads), build_text};
      r.ef = ef;
      r.efc = efc;
      const SearchFn fn = [&](const float* q, int nq, std::vector<std::vector<Hit>>* out) {
        return hnsw->Search(q, nq, c.k, {}, out);
      };
      if (!Time(fn, timing, c.reps, &r)) return false;
      r.recall = Recall(fn, recall_q, truth);
      rows->push_back(r);
    }
  }
  return true;
}

std::vector<int> ParseIntList(const std::string& s) {
  std::vector<int> v;
  for (absl::string_view part : absl::StrSplit(s, ',', absl::SkipEmpty())) {
    int x = 0;
    if (absl::SimpleAtoi(part, &x) && x > 0) v.push_back(x);
  }
  return v;
}

// Removes the temporary Nx store however the run ends.
struct TempDir {
  std::string path;
  ~TempDir() {
    if (!path.empty()) (void)RemoveAll(path);
  }
};

}  // namespace

int main(int argc, char** argv) {
  std::string store_dir, make_synthetic, ef_list = "16,32,64,128", efc_list = "40,200",
                                         tmp_base = "/tmp", cache;
  int64_t replicate = 10, reps = 30, k = 5, recall_queries = 500, seed = 1, hnsw_m = 32,
          threads = 1, build_threads = 1, syn_entries = 80000, syn_dim = 256, syn_episodes = 400;
  double query_noise = 0.01, replica_noise = 1e-3;
  bool skip_hnsw_nx = false;
  FlagSet flags(
      "retrieval_speed_bench",
      "Retrieval speed benchmark (see the header of tests/bench/retrieval_speed_bench.cc).");
  flags.String("store", &store_dir, "reference store directory to benchmark");
  flags.Int("replicate", &replicate, "also benchmark a store this many times larger (1: only 1x)");
  flags.Int("reps", &reps, "timed 25-query batches and timed single queries per backend");
  flags.Int("k", &k, "neighbours per query");
  flags.Int("recall-queries", &recall_queries, "queries for recall@k against the exact search");
  flags.Double(
      "tie-eps", &g_tie_eps,
      "count a returned hit scoring within this of the exact k-th score as found (0: strict)");
  flags.Double("query-noise", &query_noise, "Gaussian noise per dimension added to queries");
  flags.Double("replica-noise", &replica_noise, "Gaussian noise per dimension of the copies");
  flags.Int("seed", &seed, "seed for queries and replica noise");
  flags.String("ef-search", &ef_list, "comma-separated HNSW efSearch values to measure");
  flags.Int("hnsw-m", &hnsw_m, "HNSW graph degree M");
  flags.String("ef-construction", &efc_list,
               "comma-separated HNSW efConstruction values, one build each (40 is FAISS's "
               "default; near-duplicate trajectories need more)");
  flags.Int("threads", &threads, "OpenMP threads for FAISS searches");
  flags.Int("build-threads", &build_threads, "OpenMP threads for FAISS HNSW builds");
  flags.Bool("skip-hnsw-nx", &skip_hnsw_nx, "leave HNSW out at the replicated size");
  flags.String("index-cache", &cache, "directory to keep built HNSW indexes between runs");
  flags.String("tmp-dir", &tmp_base, "where the replicated store is written (and removed)");
  flags.String("make-synthetic", &make_synthetic, "write a synthetic store here and exit");
  flags.Int("synthetic-entries", &syn_entries, "entries of the synthetic store");
  flags.Int("synthetic-dim", &syn_dim, "feature dim of the synthetic store");
  flags.Int("synthetic-episodes", &syn_episodes, "episodes of the synthetic store");
  if (auto st = flags.Parse(argc - 1, argv + 1); !st.ok() || flags.help_requested()) {
    std::fputs(st.ok() ? flags.Usage().c_str() : std::string(st.message()).c_str(), stderr);
    return st.ok() ? 0 : 2;
  }
  if (!make_synthetic.empty()) {
    if (auto st = MakeSynthetic(make_synthetic, syn_entries, int(syn_dim), int(syn_episodes),
                                uint64_t(seed));
        !st.ok()) {
      std::fprintf(stderr, "%s\n", std::string(st.message()).c_str());
      return 1;
    }
    std::printf("wrote synthetic store %s (%lld entries x %lld)\n", make_synthetic.c_str(),
                (long long)syn_entries, (long long)syn_dim);
    return 0;
  }
  if (store_dir.empty() || replicate < 1 || reps < 1 || k < 1 || recall_queries < 1) {
    std::fputs("need --store DIR, --replicate >= 1, --reps >= 1, --k >= 1\n", stderr);
    return 2;
  }
  Config c;
  c.reps = int(reps);
  c.k = int(k);
  c.recall_queries = int(recall_queries);
  c.query_noise = query_noise;
  c.seed = uint64_t(seed);
  c.ef_search = ParseIntList(ef_list);
  c.ef_construction = ParseIntList(efc_list);
  c.index_cache = cache;
  c.ann.hnsw_m = int(hnsw_m);
  c.ann.threads = int(threads);
  c.ann.build_threads = int(build_threads);
  if (c.ef_search.empty() || c.ef_construction.empty()) {
    std::fputs("--ef-search and --ef-construction need positive integers\n", stderr);
    return 2;
  }

  auto store = ReferenceStore::Open(store_dir, /*verify_checksums=*/false);
  if (!store.ok()) {
    std::fprintf(stderr, "%s\n", std::string(store.status().message()).c_str());
    return 1;
  }
  std::vector<Row> rows;
  if (!BenchSize(**store, "1x", true, c, &rows)) return 1;
  if (replicate > 1) {
    TempDir tmp{JoinPath(tmp_base, "vicx-retrieval-bench-" + std::to_string(::getpid()))};
    (void)RemoveAll(tmp.path);
    std::fprintf(stderr, "[%lldx] writing the replicated store under %s\n", (long long)replicate,
                 tmp.path.c_str());
    if (auto st = WriteReplicated(**store, int(replicate), replica_noise, uint64_t(seed),
                                  JoinPath(tmp.path, "store"));
        !st.ok()) {
      std::fprintf(stderr, "%s\n", std::string(st.message()).c_str());
      return 1;
    }
    auto big = ReferenceStore::Open(JoinPath(tmp.path, "store"), /*verify_checksums=*/false);
    if (!big.ok()) {
      std::fprintf(stderr, "%s\n", std::string(big.status().message()).c_str());
      return 1;
    }
    if (!BenchSize(**big, std::to_string(replicate) + "x", !skip_hnsw_nx, c, &rows)) return 1;
  }

  // OpenBLAS (FAISS's BLAS here) runs its own pthreads for IndexFlatIP's batched GEMM.
  using GetThreads = int (*)();
  const auto openblas =
      reinterpret_cast<GetThreads>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
  std::printf("## Retrieval speed: %s\n\n", store_dir.c_str());
  std::printf(
      "Store: %s entries x %d (%s), %d shards, encoder '%s'; replicated %lldx with "
      "%.0e noise. k = %d; %lld timed 25-query batches and %lld timed single queries per "
      "row; recall@%d over %d queries against the exact search (tie tolerance %g). Hardware "
      "threads %u, "
      "FAISS OpenMP threads %d, OpenBLAS threads %s.\n\n",
      WithCommas((*store)->size()).c_str(), (*store)->dim(), DtypeName((*store)->dtype()),
      (*store)->num_shards(), (*store)->encoder_id().c_str(), (long long)replicate, replica_noise,
      c.k, (long long)reps, (long long)reps, c.k, c.recall_queries, g_tie_eps,
      std::thread::hardware_concurrency(), c.ann.threads,
      openblas ? std::to_string(openblas()).c_str() : "unknown");
  std::printf(
      "| entries | backend | threads | build | batch-25 p50 ms | batch-25 p99 ms | "
      "single p50 ms | single p99 ms | recall@%d |\n",
      c.k);
  std::printf("|---:|---|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const Row& r : rows) {
    std::printf("| %s | %s | %s | %s | %s | %s | %s | %s | %s |\n", r.entries.c_str(),
                r.backend.c_str(), r.threads.c_str(), r.build.c_str(), Ms(r.batch_p50).c_str(),
                Ms(r.batch_p99).c_str(), Ms(r.single_p50).c_str(), Ms(r.single_p99).c_str(),
                std::isnan(r.recall) ? "-" : (std::to_string(r.recall).substr(0, 5)).c_str());
  }

  std::printf(
      "\n### Exact backend vs FAISS IndexFlatIP (p50; target: exact >= 3x faster on "
      "25-query batches)\n\n");
  std::printf(
      "| entries | exact threads | batch-25: flat / exact | single: flat / exact | "
      "batch target met |\n|---:|---:|---:|---:|---|\n");
  for (const Row& flat : rows) {
    if (flat.backend != "FAISS IndexFlatIP") continue;
    for (const Row& ex : rows) {
      if (ex.entries != flat.entries || ex.backend.rfind("exact", 0) != 0) continue;
      const double rb = flat.batch_p50 / ex.batch_p50, rs = flat.single_p50 / ex.single_p50;
      std::printf("| %s | %s | %.2fx | %.2fx | %s |\n", ex.entries.c_str(), ex.threads.c_str(), rb,
                  rs, rb >= 3 ? "yes" : "no");
    }
  }

  std::printf(
      "\n### Approximate mode: per HNSW build, the smallest measured efSearch with "
      "recall@%d >= 0.95\n\n",
      c.k);
  std::printf(
      "| entries | efConstruction | build | efSearch | recall@%d | batch-25 p50 ms | "
      "single p50 ms | batch: exact(1 thread) / HNSW | single: exact(1 thread) / HNSW "
      "|\n|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
      c.k);
  std::vector<std::pair<std::string, int>> builds;  // (entries, efConstruction) in run order
  for (const Row& r : rows) {
    const std::pair<std::string, int> b{r.entries, r.efc};
    if (r.efc > 0 && std::find(builds.begin(), builds.end(), b) == builds.end()) {
      builds.push_back(b);
    }
  }
  for (const auto& [size, efc] : builds) {
    const Row* exact1 = nullptr;
    const Row* best = nullptr;
    std::string build;
    for (const Row& r : rows) {
      if (r.entries != size) continue;
      if (r.backend.rfind("exact", 0) == 0 && r.threads == "1") exact1 = &r;
      if (r.efc != efc) continue;
      build = r.build;
      if (r.recall >= 0.95 && (!best || r.ef < best->ef)) best = &r;
    }
    if (!best) {
      std::printf("| %s | %d | %s | none measured reaches 0.95 | - | - | - | - | - |\n",
                  size.c_str(), efc, build.c_str());
      continue;
    }
    std::printf("| %s | %d | %s | %d | %.3f | %s | %s | %.1fx | %.1fx |\n", size.c_str(), efc,
                build.c_str(), best->ef, best->recall, Ms(best->batch_p50).c_str(),
                Ms(best->single_p50).c_str(), exact1 ? exact1->batch_p50 / best->batch_p50 : NAN,
                exact1 ? exact1->single_p50 / best->single_p50 : NAN);
  }
  return 0;
}
