// Retrieval quality: is feature-space nearness robot-state nearness on tasks the store never saw?
//
//   retrieval_quality_bench --store S --queries DIR[,DIR...] [--k 5] [--tasks a,b]
//
// For every frame of the query datasets (held-out expert episodes: new seeds, other tasks,
// other embodiments) the frame is encoded with the store's encoder and searched in the store.
// Reported: xyz distance in mm between the query's true state and the top-1 reference's
// state, and the mean state of the top-k (the kNN estimate V2T-ICON must beat), against a
// random reference (the floor), per task; mean and median. Also encode time per frame.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>

#include "absl/strings/str_split.h"
#include "core/base/file_util.h"
#include "core/base/flags.h"
#include "core/base/rng.h"
#include "core/data/dataset.h"
#include "core/data/store.h"
#include "core/encoders/encoder.h"

using namespace vicx;

namespace {

struct Errors {
  std::vector<double> top1, topk, random, oracle;
};

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / double(v.size());
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double XyzMm(const RobotState& a, const float* b) {
  const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return 1000.0 * std::sqrt(dx * dx + dy * dy + dz * dz);
}

}  // namespace

int main(int argc, char** argv) {
  std::string store_dir, queries, tasks;
  int64_t k = 5;
  FlagSet flags("retrieval_quality_bench", "Retrieval quality on held-out episodes.");
  flags.String("store", &store_dir, "reference store");
  flags.String("queries", &queries, "comma-separated held-out dataset directories");
  flags.String("tasks", &tasks, "only these tasks (comma-separated)");
  flags.Int("k", &k, "references per query frame");
  if (auto st = flags.Parse(argc - 1, argv + 1);
      !st.ok() || flags.help_requested() || store_dir.empty()) {
    std::fputs(st.ok() ? flags.Usage().c_str() : std::string(st.message()).c_str(), stderr);
    return 2;
  }
  auto store = ReferenceStore::Open(store_dir, false);
  if (!store.ok()) {
    std::fprintf(stderr, "%s\n", std::string(store.status().message()).c_str());
    return 1;
  }
  auto encoder = MakeEncoderFor((*store)->encoder_id());
  if (!encoder.ok()) {
    std::fprintf(stderr, "%s\n", std::string(encoder.status().message()).c_str());
    return 1;
  }
  const std::vector<std::string> only = absl::StrSplit(tasks, ',', absl::SkipEmpty());
  std::printf("## Retrieval quality: store %s (%lld entries), encoder %s, k = %lld\n\n",
              store_dir.c_str(), (long long)(*store)->size(), (*store)->encoder_id().c_str(),
              (long long)k);
  // Every stored state, for the oracle: the best any encoder could retrieve from this pool.
  std::vector<float> pool;
  for (int sh = 0; sh < (*store)->num_shards(); ++sh) {
    for (int64_t r = 0; r < (*store)->shard_size(sh); ++r) {
      const RobotState st = (*store)->state(Hit{uint32_t(sh), uint32_t(r), 0});
      pool.insert(pool.end(), st.begin(), st.begin() + 3);
    }
  }
  Rng rng(12345);
  double encode_s = 0;
  int64_t encoded = 0;
  for (absl::string_view qdir_view : absl::StrSplit(queries, ',', absl::SkipEmpty())) {
    const std::string qdir(qdir_view);
    auto man = ReadManifest(qdir);
    if (!man.ok()) {
      std::fprintf(stderr, "%s\n", std::string(man.status().message()).c_str());
      return 1;
    }
    // One table per arm: a dataset may hold several (exact cross-arm pairs).
    struct Arm {
      std::map<std::string, Errors> per_task;
      Errors all;
    };
    std::map<std::string, Arm> arms;
    for (const EpisodeMeta& e : man->episodes) {
      if (!only.empty() && std::find(only.begin(), only.end(), e.task) == only.end()) continue;
      auto ep = ReadEpisode(JoinPath(JoinPath(qdir, "episodes"), e.id));
      if (!ep.ok()) return 1;
      Arm& arm = arms[e.embodiment];
      std::vector<float> q;
      ImageFeatures f;
      for (int i = 0; i < ep->meta.num_frames; ++i) {
        auto img = ReadModelFrame(*ep, i, (*encoder)->reads_mask());
        if (!img.ok()) return 1;
        const auto t0 = std::chrono::steady_clock::now();
        (void)(*encoder)->Encode(*img, &f);
        encode_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        ++encoded;
        q.insert(q.end(), f.global.begin(), f.global.end());
      }
      std::vector<std::vector<Hit>> hits;
      SearchFilter filter;
      filter.exclude_episodes = {e.id};  // no effect for held-out seeds; kept for pooled use
      if (!(*store)->Search(q.data(), ep->meta.num_frames, int(k), filter, &hits).ok()) return 1;
      Errors& t = arm.per_task[e.task];
      for (int i = 0; i < ep->meta.num_frames; ++i) {
        const RobotState truth = ep->states[size_t(i)];
        const RobotState s1 = (*store)->state(hits[size_t(i)][0]);
        float mean[3] = {0, 0, 0};
        for (const Hit& h : hits[size_t(i)]) {
          const RobotState s = (*store)->state(h);
          for (int d = 0; d < 3; ++d) mean[d] += s[d] / float(hits[size_t(i)].size());
        }
        // A random reference: any entry of a random shard.
        Hit r;
        r.shard = uint32_t(rng.NextU64() % uint64_t((*store)->num_shards()));
        r.row = uint32_t(rng.NextU64() % uint64_t((*store)->shard_size(int(r.shard))));
        const RobotState sr = (*store)->state(r);
        double best = 1e30;
        for (size_t p = 0; p < pool.size(); p += 3) {
          const double dx = truth[0] - pool[p], dy = truth[1] - pool[p + 1],
                       dz = truth[2] - pool[p + 2];
          best = std::min(best, dx * dx + dy * dy + dz * dz);
        }
        for (Errors* dst : {&t, &arm.all}) {
          dst->top1.push_back(XyzMm(truth, s1.data()));
          dst->topk.push_back(XyzMm(truth, mean));
          dst->random.push_back(XyzMm(truth, sr.data()));
          dst->oracle.push_back(1000.0 * std::sqrt(best));
        }
      }
    }
    for (const auto& [embodiment, arm] : arms) {
      std::printf("### queries %s (%s)\n\n", qdir.c_str(), embodiment.c_str());
      std::printf(
          "| task | frames | top-1 mean | top-1 median | top-%lld mean | top-%lld median | random "
          "mean | random median | oracle median |\n",
          (long long)k, (long long)k);
      std::printf("|---|---|---|---|---|---|---|---|---|\n");
      auto row = [&](const std::string& name, const Errors& e) {
        std::printf("| %s | %zu | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f |\n", name.c_str(),
                    e.top1.size(), Mean(e.top1), Median(e.top1), Mean(e.topk), Median(e.topk),
                    Mean(e.random), Median(e.random), Median(e.oracle));
      };
      for (const auto& [task, e] : arm.per_task) row(task, e);
      row("**all**", arm.all);
      std::printf(
          "\n(xyz error in mm; oracle: the pool entry nearest in state, the best any encoder can "
          "do)\n\n");
    }
  }
  std::printf("encode: %.3f ms/frame (one core, %lld frames, PNG decode excluded)\n",
              encoded ? 1e3 * encode_s / double(encoded) : 0.0, (long long)encoded);
  return 0;
}
