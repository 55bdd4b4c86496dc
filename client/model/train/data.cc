#include "client/model/train/data.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <numeric>
#include <optional>
#include <set>
#include <type_traits>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "core/base/file_util.h"
#include "core/base/progress.h"
#include "core/base/sha256.h"
#include "core/base/status_macros.h"
#include "core/v2t/model.h"

namespace vicx::train {
namespace {

constexpr char kNeighbourMagic[8] = {'V', 'I', 'C', 'X', 'N', 'B', 'R', '1'};

template <typename T>
void Put(std::string* out, const T& v) {
  out->append(reinterpret_cast<const char*>(&v), sizeof(T));
}

std::string EncodeNeighbours(const std::string& key, const std::vector<int32_t>& table,
                             int64_t rows, int n) {
  std::string out(kNeighbourMagic, sizeof(kNeighbourMagic));
  Put(&out, uint32_t(key.size()));
  out += key;
  Put(&out, uint64_t(rows));
  Put(&out, uint32_t(n));
  out.append(reinterpret_cast<const char*>(table.data()), table.size() * sizeof(int32_t));
  return out;
}

// The cached table of `rows` x `n` entries, each a row below `targets`, if the file holds one
// for `key`; nullopt otherwise (a stale or damaged cache is simply recomputed).
std::optional<std::vector<int32_t>> DecodeNeighbours(const std::string& bytes,
                                                     const std::string& key, int64_t rows, int n,
                                                     int64_t targets) {
  size_t off = 0;
  auto take = [&](void* dst, size_t len) {
    if (bytes.size() - off < len) return false;
    std::memcpy(dst, bytes.data() + off, len);
    off += len;
    return true;
  };
  char magic[8];
  uint32_t key_len = 0, file_n = 0;
  uint64_t file_rows = 0;
  if (!take(magic, 8) || std::memcmp(magic, kNeighbourMagic, 8) != 0) return std::nullopt;
  if (!take(&key_len, 4) || key_len != key.size() || bytes.size() - off < key_len)
    return std::nullopt;
  if (bytes.compare(off, key_len, key) != 0) return std::nullopt;
  off += key_len;
  if (!take(&file_rows, 8) || !take(&file_n, 4)) return std::nullopt;
  if (file_rows != uint64_t(rows) || file_n != uint32_t(n)) return std::nullopt;
  const size_t count = size_t(rows) * size_t(n);
  if (bytes.size() - off != count * sizeof(int32_t)) return std::nullopt;
  std::vector<int32_t> table(count);
  std::memcpy(table.data(), bytes.data() + off, count * sizeof(int32_t));
  for (int32_t v : table) {
    if (v < -1 || v >= targets) return std::nullopt;
  }
  return table;
}

// What makes two episodes the same rollout in different looks: the task and the seed, which
// the episode id ends with ("<task>-<arm>-s<seed>").
std::string RolloutKey(const StoreEpisode& e) {
  const size_t dash = e.id.rfind('-');
  return absl::StrCat(e.task, "/", dash == std::string::npos ? e.id : e.id.substr(dash + 1));
}

// For every query (a row of `query_store` standing for the rollout of `store`'s episode
// `episode[i]`), its top-N rows of `store` outside that rollout: not its own episode, nor the
// same rollout in another arm, whose frames would give its states away.
absl::Status ComputeNeighbours(const ReferenceStore& store, const ReferenceStore& query_store,
                               const std::vector<Hit>& queries,
                               const std::vector<uint32_t>& episode,
                               const std::vector<int64_t>& shard_base, const DataOptions& o,
                               std::vector<int32_t>* table) {
  const int n = o.max_refs;
  table->assign(queries.size() * size_t(n), -1);
  if (n == 0) return absl::OkStatus();
  // One search per episode: all its rows share the same exclusion filter.
  std::map<uint32_t, std::vector<size_t>> by_episode;
  for (size_t q = 0; q < queries.size(); ++q) by_episode[episode[q]].push_back(q);
  std::map<std::string, std::vector<std::string>> same_rollout;
  for (const StoreEpisode& e : store.episodes()) same_rollout[RolloutKey(e)].push_back(e.id);
  const int dim = store.dim();
  std::unique_ptr<Progress> progress;
  if (o.progress) progress = std::make_unique<Progress>("neighbours", by_episode.size(), 0);
  std::vector<float> features;
  std::vector<std::vector<Hit>> hits;
  for (const auto& [ep, rows] : by_episode) {
    features.resize(rows.size() * size_t(dim));
    for (size_t i = 0; i < rows.size(); ++i)
      query_store.feature(queries[rows[i]], &features[i * size_t(dim)]);
    SearchFilter filter;
    filter.exclude_episodes = same_rollout[RolloutKey(store.episodes()[ep])];
    VICX_RETURN_IF_ERROR(
        store.Search(features.data(), int(rows.size()), n, filter, &hits, o.threads));
    for (size_t i = 0; i < rows.size(); ++i) {
      int32_t* dst = &(*table)[rows[i] * size_t(n)];
      for (size_t j = 0; j < hits[i].size() && j < size_t(n); ++j) {
        dst[j] = int32_t(shard_base[hits[i][j].shard] + hits[i][j].row);
      }
    }
    if (progress) progress->Advance(1, int64_t(rows.size()));
  }
  if (progress) progress->Finish();
  return absl::OkStatus();
}

std::vector<int64_t> ShardBase(const ReferenceStore& store) {
  std::vector<int64_t> base;
  int64_t r = 0;
  for (int s = 0; s < store.num_shards(); ++s) {
    base.push_back(r);
    r += store.shard_size(s);
  }
  return base;
}

}  // namespace

absl::StatusOr<std::string> NeighbourCacheKey(const std::string& store_dir, int max_refs) {
  VICX_ASSIGN_OR_RETURN(std::string sha, Sha256File(JoinPath(store_dir, "manifest.json")));
  return absl::StrCat("manifest-sha256=", sha, ";N=", max_refs, ";excluded=rollout");
}

absl::StatusOr<TrainingData> LoadTrainingData(const ReferenceStore& store,
                                              const std::string& store_dir, const DataOptions& o) {
  if (o.max_refs < 0) return absl::InvalidArgumentError("max_refs must be >= 0");
  if (store.size() > int64_t(INT32_MAX)) {
    return absl::InvalidArgumentError("store has more rows than the neighbour table can index");
  }
  TrainingData d;
  d.image_dim = store.image_dim();
  d.max_refs = o.max_refs;
  d.rows = store.size();
  d.images.resize(size_t(d.rows) * size_t(d.image_dim));
  d.states.resize(size_t(d.rows) * kStateDim);
  d.episode.resize(size_t(d.rows));
  d.frame.resize(size_t(d.rows));
  const std::vector<int64_t> shard_base = ShardBase(store);
  int64_t r = 0;
  for (int s = 0; s < store.num_shards(); ++s) {
    for (int64_t i = 0; i < store.shard_size(s); ++i, ++r) {
      const Hit h{uint32_t(s), uint32_t(i), 0.f};
      store.image_vector(h, &d.images[size_t(r) * size_t(d.image_dim)]);
      const auto s_norm = v2t::NormalizeState(store.bounds(), store.state(h));
      std::copy(s_norm.begin(), s_norm.end(), &d.states[size_t(r) * kStateDim]);
      d.episode[size_t(r)] = store.episode_index(h);
      d.frame[size_t(r)] = store.frame(h);
    }
  }

  // Sequences: rows of one episode in frame order, split wherever a frame is missing.
  std::vector<int64_t> order(size_t(d.rows));
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int64_t a, int64_t b) {
    if (d.episode[size_t(a)] != d.episode[size_t(b)])
      return d.episode[size_t(a)] < d.episode[size_t(b)];
    if (d.frame[size_t(a)] != d.frame[size_t(b)]) return d.frame[size_t(a)] < d.frame[size_t(b)];
    return a < b;
  });
  for (size_t i = 0; i < order.size(); ++i) {
    const int64_t row = order[i];
    const bool starts_episode = i == 0 || d.episode[size_t(order[i - 1])] != d.episode[size_t(row)];
    if (starts_episode) ++d.num_episodes;
    if (starts_episode || d.frame[size_t(order[i - 1])] + 1 != d.frame[size_t(row)]) {
      d.sequences.emplace_back();
    }
    d.sequences.back().push_back(row);
  }

  // Neighbours, from the cache when it was made for this exact store and N.
  std::string key, cache_path;
  if (!o.cache_dir.empty()) {
    VICX_ASSIGN_OR_RETURN(key, NeighbourCacheKey(store_dir, o.max_refs));
    cache_path = JoinPath(o.cache_dir, kNeighboursFile);
    if (PathExists(cache_path)) {
      absl::StatusOr<std::string> bytes = ReadFile(cache_path);
      if (!bytes.ok()) return bytes.status();
      if (auto table = DecodeNeighbours(*bytes, key, d.rows, o.max_refs, d.rows)) {
        d.neighbours = std::move(*table);
        spdlog::info("train: neighbour table read from {}", cache_path);
        return d;
      }
      spdlog::info("train: {} was made for another store or N; recomputing", cache_path);
    }
  }
  spdlog::info("train: computing the top-{} cross-episode neighbours of {} rows", o.max_refs,
               d.rows);
  std::vector<Hit> queries;
  queries.reserve(size_t(d.rows));
  for (int s = 0; s < store.num_shards(); ++s) {
    for (int64_t i = 0; i < store.shard_size(s); ++i)
      queries.push_back(Hit{uint32_t(s), uint32_t(i), 0.f});
  }
  VICX_RETURN_IF_ERROR(
      ComputeNeighbours(store, store, queries, d.episode, shard_base, o, &d.neighbours));
  if (!cache_path.empty()) {
    VICX_RETURN_IF_ERROR(
        WriteFileAtomic(cache_path, EncodeNeighbours(key, d.neighbours, d.rows, o.max_refs)));
  }
  return d;
}

absl::Status AddAugmentedView(const ReferenceStore& store, const std::string& store_dir,
                              const std::string& view_dir, const DataOptions& o, TrainingData* d) {
  VICX_ASSIGN_OR_RETURN(auto view, ReferenceStore::Open(view_dir));
  auto refuse = [&](const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat("--augment-stores: '", view_dir, "' ", what));
  };
  if (view->encoder_id() != store.encoder_id())
    return refuse(absl::StrCat("has another encoder than the store '", store_dir, "'"));
  if (view->image_dim() != store.image_dim())
    return refuse(absl::StrCat("has other image vectors than the store '", store_dir, "'"));

  // The main store's episodes by rollout; one rollout in several arms there is ambiguous unless
  // the view's episode is one of them.
  std::map<std::string, std::vector<uint32_t>> main_of;
  for (size_t e = 0; e < store.episodes().size(); ++e)
    main_of[RolloutKey(store.episodes()[e])].push_back(uint32_t(e));
  std::map<std::pair<uint32_t, uint32_t>, int64_t> main_row;  // (episode, frame) -> row
  for (int64_t r = 0; r < d->rows; ++r) main_row[{d->episode[size_t(r)], d->frame[size_t(r)]}] = r;
  const std::vector<int64_t> main_base = ShardBase(store);
  auto main_hit = [&](int64_t r) {
    const auto s =
        size_t(std::upper_bound(main_base.begin(), main_base.end(), r) - main_base.begin() - 1);
    return Hit{uint32_t(s), uint32_t(r - main_base[s]), 0.f};
  };

  TrainingData::View v;
  v.store_dir = view_dir;
  v.arm_morph = view->arm_morph();
  v.row_of.assign(size_t(d->rows), -1);
  std::vector<Hit> queries;
  std::vector<uint32_t> query_episode;
  std::set<std::string> arms;
  int64_t unmatched = 0;
  for (int s = 0; s < view->num_shards(); ++s) {
    for (int64_t i = 0; i < view->shard_size(s); ++i) {
      const Hit h{uint32_t(s), uint32_t(i), 0.f};
      const StoreEpisode& ve = view->episode(h);
      auto found = main_of.find(RolloutKey(ve));
      int64_t r = -1;
      if (found != main_of.end()) {
        uint32_t ep = found->second.front();
        if (found->second.size() > 1) {
          auto same = std::find_if(found->second.begin(), found->second.end(),
                                   [&](uint32_t e) { return store.episodes()[e].id == ve.id; });
          if (same == found->second.end()) {
            return refuse(absl::StrCat("holds episode '", ve.id, "', whose rollout the store '",
                                       store_dir, "' holds in several arms"));
          }
          ep = *same;
        }
        auto row = main_row.find({ep, view->frame(h)});
        if (row != main_row.end()) r = row->second;
      }
      if (r < 0) {
        ++unmatched;
        continue;
      }
      const RobotState a = view->state(h), b = store.state(main_hit(r));
      for (int k = 0; k < kStateDim; ++k) {
        if (std::abs(a[size_t(k)] - b[size_t(k)]) > 1e-5f) {
          return refuse(absl::StrCat("episode '", ve.id, "' frame ", view->frame(h),
                                     " has another state than '",
                                     store.episodes()[d->episode[size_t(r)]].id, "' of the store '",
                                     store_dir, "': not the same rollout"));
        }
      }
      if (v.row_of[size_t(r)] >= 0) {
        return refuse(absl::StrCat("holds frame ", view->frame(h), " of '", ve.id, "' twice"));
      }
      v.row_of[size_t(r)] = int32_t(queries.size());
      v.main_row.push_back(r);
      queries.push_back(h);
      query_episode.push_back(d->episode[size_t(r)]);
      arms.insert(ve.embodiment);
    }
  }
  if (queries.empty()) {
    return refuse(absl::StrCat("holds none of the rollouts of the store '", store_dir, "'"));
  }
  if (unmatched > 0) {
    spdlog::info("train: {} rows of the view '{}' show rollouts the store lacks; left out",
                 unmatched, view_dir);
  }
  v.embodiments.assign(arms.begin(), arms.end());
  v.images.resize(size_t(v.rows()) * size_t(d->image_dim));
  for (size_t q = 0; q < queries.size(); ++q)
    view->image_vector(queries[q], &v.images[q * size_t(d->image_dim)]);

  // Both tables from the cache when it was made for these two stores and N.
  std::string key;
  if (!o.cache_dir.empty()) {
    VICX_ASSIGN_OR_RETURN(std::string main_key, NeighbourCacheKey(store_dir, d->max_refs));
    VICX_ASSIGN_OR_RETURN(std::string view_sha, Sha256File(JoinPath(view_dir, "manifest.json")));
    key = absl::StrCat(main_key, ";view-manifest-sha256=", view_sha);
  }
  auto cached = [&](const std::string& suffix, int64_t targets,
                    auto compute) -> absl::StatusOr<std::vector<int32_t>> {
    const std::string path =
        o.cache_dir.empty() ? ""
                            : JoinPath(o.cache_dir, absl::StrCat("neighbours-view", d->views.size(),
                                                                 suffix, ".bin"));
    if (!path.empty() && PathExists(path)) {
      VICX_ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
      if (auto table = DecodeNeighbours(bytes, key, v.rows(), d->max_refs, targets)) return *table;
    }
    std::vector<int32_t> table;
    VICX_RETURN_IF_ERROR(compute(&table));
    if (!path.empty()) {
      VICX_RETURN_IF_ERROR(
          WriteFileAtomic(path, EncodeNeighbours(key, table, v.rows(), d->max_refs)));
    }
    return table;
  };
  VICX_ASSIGN_OR_RETURN(
      v.neighbours, cached("", d->rows, [&](std::vector<int32_t>* table) {
        spdlog::info("train: computing the neighbours of the view '{}' ({} rows, arm morph {} px)",
                     view_dir, v.rows(), v.arm_morph);
        return ComputeNeighbours(store, *view, queries, query_episode, main_base, o, table);
      }));
  if (o.own_refs) {
    VICX_ASSIGN_OR_RETURN(
        v.own_neighbours, cached("-own", v.rows(), [&](std::vector<int32_t>* table) {
          spdlog::info("train: computing the neighbours of the view '{}' in its own pool",
                       view_dir);
          // Rows of the view store's own numbering, then as view rows; a hit on a row the view
          // left out (a rollout the main store lacks) is dropped.
          std::vector<uint32_t> own_episode;
          for (const Hit& h : queries) own_episode.push_back(view->episode_index(h));
          const std::vector<int64_t> view_base = ShardBase(*view);
          std::vector<int32_t> compact(size_t(view->size()), -1);
          for (size_t q = 0; q < queries.size(); ++q)
            compact[size_t(view_base[queries[q].shard] + queries[q].row)] = int32_t(q);
          VICX_RETURN_IF_ERROR(
              ComputeNeighbours(*view, *view, queries, own_episode, view_base, o, table));
          const size_t n = size_t(d->max_refs);
          for (size_t q = 0; q < queries.size(); ++q) {
            int32_t* row = table->data() + q * n;
            size_t kept = 0;
            for (size_t j = 0; j < n; ++j) {
              if (row[j] >= 0 && compact[size_t(row[j])] >= 0)
                row[kept++] = compact[size_t(row[j])];
            }
            std::fill(row + kept, row + n, -1);
          }
          return absl::OkStatus();
        }));
  }
  d->views.push_back(std::move(v));
  return absl::OkStatus();
}

void ShiftImageVector(const ShiftOptions& s, int dy, int dx, float* v) {
  const int h = s.grid_h, w = s.grid_w, c = s.patch_dim;
  auto shift = [&](float* grid, int channels, float fill) {
    std::vector<float> src(grid, grid + size_t(h) * w * channels);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const int sy = y - dy, sx = x - dx;
        const bool inside = sy >= 0 && sy < h && sx >= 0 && sx < w;
        for (int k = 0; k < channels; ++k) {
          grid[(size_t(y) * w + x) * channels + k] =
              inside ? src[(size_t(sy) * w + sx) * channels + k] : fill;
        }
      }
    }
  };
  shift(v, c, 0.f);
  float* g = v + size_t(h) * w * c;
  shift(g, 1, *std::min_element(g, g + s.global_dim));
  double mean = 0, norm = 0;
  for (int i = 0; i < s.global_dim; ++i) mean += g[i];
  mean /= s.global_dim;
  for (int i = 0; i < s.global_dim; ++i) norm += (g[i] - mean) * (g[i] - mean);
  const double scale = norm > 0 ? 1 / std::sqrt(norm) : 0;
  for (int i = 0; i < s.global_dim; ++i) g[i] = float((g[i] - mean) * scale);
}

void WindowSampler::Windows::Add(std::vector<int64_t> run, int window) {
  total += int64_t(run.size()) - window + 1;
  cum.push_back(total);
  runs.push_back(std::move(run));
}

WindowSampler::WindowSampler(const TrainingData& data, int window, double full_refs_prob,
                             uint64_t seed, double view_prob, const ShiftOptions& shift,
                             double own_refs_prob)
    : data_(data),
      window_(window),
      full_refs_prob_(full_refs_prob),
      view_prob_(data.views.empty() ? 0 : view_prob),
      own_refs_prob_(own_refs_prob),
      shift_(shift),
      rng_(SeedFor(seed, "vicx-train-windows")) {
  for (const std::vector<int64_t>& seq : data_.sequences) {
    if (int64_t(seq.size()) < window_) {
      ++skipped_;
      continue;
    }
    main_.Add(seq, window_);
  }
  // A view's runs: the stretches of each main run that it covers.
  for (const TrainingData::View& v : data_.views) {
    Windows& w = views_.emplace_back();
    for (const std::vector<int64_t>& seq : main_.runs) {
      std::vector<int64_t> run;
      for (size_t i = 0; i <= seq.size(); ++i) {
        if (i < seq.size() && v.row_of[size_t(seq[i])] >= 0) {
          run.push_back(seq[i]);
          continue;
        }
        if (int64_t(run.size()) >= window_) w.Add(run, window_);
        run.clear();
      }
    }
  }
}

void WindowSampler::Sample(int batch, Batch* out) {
  const int t_len = window_, n = data_.max_refs, dim = data_.image_dim;
  out->batch = batch;
  out->window = t_len;
  out->refs = n;
  out->image_dim = dim;
  const size_t frames = size_t(batch) * size_t(t_len);
  out->query.resize(frames * size_t(dim));
  out->ref_image.assign(frames * size_t(n) * size_t(dim), 0.f);
  out->ref_state.assign(frames * size_t(n) * kStateDim, 0.f);
  out->num_valid.assign(frames, 0);
  out->target.resize(frames * kStateDim);
  if (main_.total == 0) return;
  for (int b = 0; b < batch; ++b) {
    // The source first (the main store or a view, uniformly among views), then uniform over
    // its windows == a run by its window count, then a uniform start.
    const TrainingData::View* view = nullptr;
    const Windows* windows = &main_;
    if (view_prob_ > 0 && rng_.Uniform() < view_prob_) {
      const size_t k =
          std::min(data_.views.size() - 1, size_t(rng_.Uniform() * double(data_.views.size())));
      if (views_[k].total > 0) {
        view = &data_.views[k];
        windows = &views_[k];
      }
    }
    const auto w = int64_t(rng_.Uniform() * double(windows->total));
    const size_t u = size_t(std::upper_bound(windows->cum.begin(), windows->cum.end(), w) -
                            windows->cum.begin() - 1);
    const std::vector<int64_t>& seq = windows->runs[u];
    const int64_t start = w - windows->cum[u];
    int refs = n;
    if (n > 0 && rng_.Uniform() >= full_refs_prob_) refs = int(rng_.Uniform() * n);  // 0..N-1
    // References from the view's own pool are its rows (images of its arm, states of the rows
    // they stand for); otherwise rows of the main store.
    const bool own = view && !view->own_neighbours.empty() && own_refs_prob_ > 0 &&
                     rng_.Uniform() < own_refs_prob_;
    const std::vector<float>& images = view ? view->images : data_.images;
    const std::vector<int32_t>& neighbours =
        own ? view->own_neighbours : (view ? view->neighbours : data_.neighbours);
    const std::vector<float>& ref_images = own ? view->images : data_.images;
    for (int t = 0; t < t_len; ++t) {
      const size_t f = size_t(b) * size_t(t_len) + size_t(t);
      const int64_t row = seq[size_t(start + t)];
      const auto src = size_t(view ? view->row_of[size_t(row)] : row);
      std::memcpy(&out->query[f * size_t(dim)], &images[src * size_t(dim)],
                  sizeof(float) * size_t(dim));
      std::memcpy(&out->target[f * kStateDim], &data_.states[size_t(row) * kStateDim],
                  sizeof(float) * kStateDim);
      const int32_t* nb = neighbours.data() + src * size_t(n);
      int valid = 0;
      while (valid < refs && nb[valid] >= 0) {
        const size_t slot = f * size_t(n) + size_t(valid);
        const auto ref_row = size_t(own ? view->main_row[size_t(nb[valid])] : nb[valid]);
        std::memcpy(&out->ref_image[slot * size_t(dim)],
                    &ref_images[size_t(nb[valid]) * size_t(dim)], sizeof(float) * size_t(dim));
        std::memcpy(&out->ref_state[slot * kStateDim], &data_.states[ref_row * kStateDim],
                    sizeof(float) * kStateDim);
        ++valid;
      }
      out->num_valid[f] = valid;
    }
    if (shift_.prob > 0 && shift_.max_cells > 0 && rng_.Uniform() < shift_.prob) {
      const int span = 2 * shift_.max_cells + 1;
      int dy = 0, dx = 0;
      while (dy == 0 && dx == 0) {
        dy = std::min(span - 1, int(rng_.Uniform() * span)) - shift_.max_cells;
        dx = std::min(span - 1, int(rng_.Uniform() * span)) - shift_.max_cells;
      }
      for (int t = 0; t < t_len; ++t) {
        const size_t f = size_t(b) * size_t(t_len) + size_t(t);
        ShiftImageVector(shift_, dy, dx, &out->query[f * size_t(dim)]);
        for (int j = 0; j < out->num_valid[f]; ++j)
          ShiftImageVector(shift_, dy, dx,
                           &out->ref_image[(f * size_t(n) + size_t(j)) * size_t(dim)]);
      }
    }
  }
}

static_assert(std::is_trivially_copyable_v<Rng> && sizeof(Rng) == 4 * sizeof(uint64_t),
              "the sampler checkpoints Rng by its bytes");

std::array<uint64_t, 4> WindowSampler::rng_state() const {
  std::array<uint64_t, 4> s;
  std::memcpy(s.data(), &rng_, sizeof(Rng));
  return s;
}

void WindowSampler::set_rng_state(const std::array<uint64_t, 4>& s) {
  std::memcpy(static_cast<void*>(&rng_), s.data(), sizeof(Rng));
}

}  // namespace vicx::train
