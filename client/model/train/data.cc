#include "client/model/train/data.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <numeric>
#include <optional>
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
                             const TrainingData& d) {
  std::string out(kNeighbourMagic, sizeof(kNeighbourMagic));
  Put(&out, uint32_t(key.size()));
  out += key;
  Put(&out, uint64_t(d.rows));
  Put(&out, uint32_t(d.max_refs));
  out.append(reinterpret_cast<const char*>(table.data()), table.size() * sizeof(int32_t));
  return out;
}

// The cached table if the file holds one for `key` and this store's shape; nullopt otherwise
// (a stale or damaged cache is simply recomputed).
std::optional<std::vector<int32_t>> DecodeNeighbours(const std::string& bytes,
                                                     const std::string& key, int64_t rows, int n) {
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
    if (v < -1 || v >= rows) return std::nullopt;
  }
  return table;
}

// For every row of `query_store` (whose rows are aligned with `store`'s), its top-N rows of
// `store` outside its own episode.
absl::Status ComputeNeighbours(const ReferenceStore& store, const ReferenceStore& query_store,
                               const std::vector<int64_t>& shard_base, const DataOptions& o,
                               const TrainingData* d, std::vector<int32_t>* table) {
  const int n = d->max_refs;
  table->assign(size_t(d->rows) * size_t(n), -1);
  if (n == 0) return absl::OkStatus();
  // One search per episode: all its rows share the same exclusion filter.
  std::map<uint32_t, std::vector<int64_t>> by_episode;
  for (int64_t r = 0; r < d->rows; ++r) by_episode[d->episode[size_t(r)]].push_back(r);
  const int dim = store.dim();
  std::unique_ptr<Progress> progress;
  if (o.progress) progress = std::make_unique<Progress>("neighbours", by_episode.size(), 0);
  std::vector<float> queries;
  std::vector<std::vector<Hit>> hits;
  for (const auto& [ep, rows] : by_episode) {
    queries.resize(rows.size() * size_t(dim));
    for (size_t i = 0; i < rows.size(); ++i) {
      const int64_t r = rows[i];
      const auto shard = uint32_t(std::upper_bound(shard_base.begin(), shard_base.end(), r) -
                                  shard_base.begin() - 1);
      query_store.feature(Hit{shard, uint32_t(r - shard_base[shard]), 0.f},
                          &queries[i * size_t(dim)]);
    }
    SearchFilter filter;
    filter.exclude_episodes = {store.episodes()[ep].id};
    VICX_RETURN_IF_ERROR(
        store.Search(queries.data(), int(rows.size()), n, filter, &hits, o.threads));
    for (size_t i = 0; i < rows.size(); ++i) {
      int32_t* dst = &(*table)[size_t(rows[i]) * size_t(n)];
      for (size_t j = 0; j < hits[i].size() && j < size_t(n); ++j) {
        dst[j] = int32_t(shard_base[hits[i][j].shard] + hits[i][j].row);
      }
    }
    if (progress) progress->Advance(1, int64_t(rows.size()));
  }
  if (progress) progress->Finish();
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::string> NeighbourCacheKey(const std::string& store_dir, int max_refs) {
  VICX_ASSIGN_OR_RETURN(std::string sha, Sha256File(JoinPath(store_dir, "manifest.json")));
  return absl::StrCat("manifest-sha256=", sha, ";N=", max_refs);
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
  std::vector<int64_t> shard_base;
  int64_t r = 0;
  for (int s = 0; s < store.num_shards(); ++s) {
    shard_base.push_back(r);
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
      if (auto table = DecodeNeighbours(*bytes, key, d.rows, o.max_refs)) {
        d.neighbours = std::move(*table);
        spdlog::info("train: neighbour table read from {}", cache_path);
        return d;
      }
      spdlog::info("train: {} was made for another store or N; recomputing", cache_path);
    }
  }
  spdlog::info("train: computing the top-{} cross-episode neighbours of {} rows", o.max_refs,
               d.rows);
  VICX_RETURN_IF_ERROR(ComputeNeighbours(store, store, shard_base, o, &d, &d.neighbours));
  if (!cache_path.empty()) {
    VICX_RETURN_IF_ERROR(WriteFileAtomic(cache_path, EncodeNeighbours(key, d.neighbours, d)));
  }
  return d;
}

absl::Status AddAugmentedView(const ReferenceStore& store, const std::string& store_dir,
                              const std::string& view_dir, const DataOptions& o, TrainingData* d) {
  VICX_ASSIGN_OR_RETURN(auto view, ReferenceStore::Open(view_dir));
  auto mismatch = [&](const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat("--augment-stores: '", view_dir, "' ", what,
                                                   " than the store '", store_dir, "'"));
  };
  if (view->encoder_id() != store.encoder_id()) return mismatch("has another encoder");
  if (view->image_dim() != store.image_dim()) return mismatch("has other image vectors");
  if (view->num_shards() != store.num_shards()) return mismatch("has other shards");
  std::vector<int64_t> shard_base;
  TrainingData::View v;
  v.store_dir = view_dir;
  v.arm_morph = view->arm_morph();
  v.images.resize(size_t(d->rows) * size_t(d->image_dim));
  int64_t r = 0;
  for (int s = 0; s < store.num_shards(); ++s) {
    shard_base.push_back(r);
    if (view->shard_size(s) != store.shard_size(s)) return mismatch("has other shard sizes");
    for (int64_t i = 0; i < store.shard_size(s); ++i, ++r) {
      const Hit h{uint32_t(s), uint32_t(i), 0.f};
      if (view->episode(h).id != store.episode(h).id || view->frame(h) != store.frame(h)) {
        return mismatch(absl::StrCat("holds other frames (shard ", s, " row ", i, ")"));
      }
      view->image_vector(h, &v.images[size_t(r) * size_t(d->image_dim)]);
    }
  }
  std::string key, cache_path;
  if (!o.cache_dir.empty()) {
    VICX_ASSIGN_OR_RETURN(std::string main_key, NeighbourCacheKey(store_dir, d->max_refs));
    VICX_ASSIGN_OR_RETURN(std::string view_sha, Sha256File(JoinPath(view_dir, "manifest.json")));
    key = absl::StrCat(main_key, ";view-manifest-sha256=", view_sha);
    cache_path = JoinPath(o.cache_dir, absl::StrCat("neighbours-view", d->views.size(), ".bin"));
    if (PathExists(cache_path)) {
      VICX_ASSIGN_OR_RETURN(std::string bytes, ReadFile(cache_path));
      if (auto table = DecodeNeighbours(bytes, key, d->rows, d->max_refs)) {
        v.neighbours = std::move(*table);
        d->views.push_back(std::move(v));
        return absl::OkStatus();
      }
    }
  }
  spdlog::info("train: computing the neighbours of the view '{}' (arm morph {} px)", view_dir,
               v.arm_morph);
  VICX_RETURN_IF_ERROR(ComputeNeighbours(store, *view, shard_base, o, d, &v.neighbours));
  if (!cache_path.empty()) {
    VICX_RETURN_IF_ERROR(WriteFileAtomic(cache_path, EncodeNeighbours(key, v.neighbours, *d)));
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

WindowSampler::WindowSampler(const TrainingData& data, int window, double full_refs_prob,
                             uint64_t seed, double view_prob, const ShiftOptions& shift)
    : data_(data),
      window_(window),
      full_refs_prob_(full_refs_prob),
      view_prob_(data.views.empty() ? 0 : view_prob),
      shift_(shift),
      rng_(SeedFor(seed, "vicx-train-windows")) {
  cum_.push_back(0);
  for (size_t i = 0; i < data_.sequences.size(); ++i) {
    const int64_t len = int64_t(data_.sequences[i].size());
    if (len < window_) {
      ++skipped_;
      continue;
    }
    usable_.push_back(int(i));
    total_windows_ += len - window_ + 1;
    cum_.push_back(total_windows_);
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
  if (total_windows_ == 0) return;
  for (int b = 0; b < batch; ++b) {
    // Uniform over all windows == episode by its window count, then a uniform start.
    const auto w = int64_t(rng_.Uniform() * double(total_windows_));
    const size_t u = size_t(std::upper_bound(cum_.begin(), cum_.end(), w) - cum_.begin() - 1);
    const std::vector<int64_t>& seq = data_.sequences[size_t(usable_[u])];
    const int64_t start = w - cum_[u];
    int refs = n;
    if (n > 0 && rng_.Uniform() >= full_refs_prob_) refs = int(rng_.Uniform() * n);  // 0..N-1
    const std::vector<float>* images = &data_.images;
    const std::vector<int32_t>* neighbours = &data_.neighbours;
    if (view_prob_ > 0 && rng_.Uniform() < view_prob_) {
      const auto& v = data_.views[std::min(data_.views.size() - 1,
                                           size_t(rng_.Uniform() * double(data_.views.size())))];
      images = &v.images;
      neighbours = &v.neighbours;
    }
    for (int t = 0; t < t_len; ++t) {
      const size_t f = size_t(b) * size_t(t_len) + size_t(t);
      const int64_t row = seq[size_t(start + t)];
      std::memcpy(&out->query[f * size_t(dim)], &(*images)[size_t(row) * size_t(dim)],
                  sizeof(float) * size_t(dim));
      std::memcpy(&out->target[f * kStateDim], &data_.states[size_t(row) * kStateDim],
                  sizeof(float) * kStateDim);
      const int32_t* nb = neighbours->data() + size_t(row) * size_t(n);
      int valid = 0;
      while (valid < refs && nb[valid] >= 0) {
        const size_t slot = f * size_t(n) + size_t(valid);
        std::memcpy(&out->ref_image[slot * size_t(dim)],
                    &data_.images[size_t(nb[valid]) * size_t(dim)], sizeof(float) * size_t(dim));
        std::memcpy(&out->ref_state[slot * kStateDim], &data_.states[size_t(nb[valid]) * kStateDim],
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
