// AnnIndex: FAISS IndexFlatIP / IndexHNSWFlat over a ReferenceStore (see ann_index.h).
#include "core/ann/ann_index.h"

#include <fcntl.h>
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <new>
#include <set>
#include <utility>

#include <faiss/IndexFlat.h>
#include <faiss/IndexHNSW.h>
#include <faiss/impl/FaissException.h>
#include <faiss/impl/HNSW.h>
#include <faiss/impl/IDSelector.h>
#include <faiss/impl/io.h>
#include <faiss/index_io.h>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/base/sha256.h"
#include "core/base/status_macros.h"

namespace vicx {
namespace {

using nlohmann::json;
using FaissId = faiss::Index::idx_t;

constexpr char kFileMagic[8] = {'V', 'I', 'C', 'X', 'A', 'N', 'N', '1'};
constexpr char kFileFormat[] = "vicx-ann";
constexpr int kFileVersion = 2;  // 2: payload size and sha256 in the header
constexpr uint32_t kMaxHeaderBytes = 16u << 20;
constexpr int kMaxK = 1024;
// Rows converted to fp32 and added per FAISS add() call, so a build never holds a second full
// copy of the features beside the index.
constexpr int64_t kAddChunk = 16384;

// Sets the calling thread's OpenMP team size for FAISS and restores the caller's on exit, so a
// search never changes what the rest of the process gets from OpenMP.
class ScopedOmpThreads {
 public:
  explicit ScopedOmpThreads(int n) : saved_(omp_get_max_threads()) {
    omp_set_num_threads(std::max(1, n));
  }
  ~ScopedOmpThreads() { omp_set_num_threads(saved_); }
  ScopedOmpThreads(const ScopedOmpThreads&) = delete;
  ScopedOmpThreads& operator=(const ScopedOmpThreads&) = delete;

 private:
  int saved_;
};

// Runs `f`, turning anything FAISS (or the allocator) throws into a Status.
template <typename F>
absl::Status Guard(const char* what, F&& f) {
  try {
    return f();
  } catch (const faiss::FaissException& e) {
    return absl::InternalError(absl::StrCat(what, ": FAISS: ", e.what()));
  } catch (const std::bad_alloc&) {
    return absl::ResourceExhaustedError(absl::StrCat(what, ": out of memory"));
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat(what, ": ", e.what()));
  } catch (...) {
    return absl::InternalError(absl::StrCat(what, ": unknown exception"));
  }
}

bool KnownKind(const std::string& k) { return k == "flat" || k == "hnsw"; }

std::vector<int64_t> ShardEntries(const ReferenceStore& store) {
  std::vector<int64_t> n(size_t(store.num_shards()));
  for (int s = 0; s < store.num_shards(); ++s) n[size_t(s)] = store.shard_size(s);
  return n;
}

// A hash of up to 64 evenly spaced rows' features per shard: cheap, and enough to tell a
// rebuilt store with the same size and encoder from the one an index was built for.
std::string FeatureFingerprint(const ReferenceStore& store) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  auto mix = [&h](const void* p, size_t n) {
    for (size_t i = 0; i < n; ++i) {
      h ^= static_cast<const uint8_t*>(p)[i];
      h *= 1099511628211ull;
    }
  };
  std::vector<float> f(size_t(store.dim()));
  for (int s = 0; s < store.num_shards(); ++s) {
    const int64_t n = store.shard_size(s);
    const int64_t samples = std::min<int64_t>(n, 64);
    for (int64_t i = 0; i < samples; ++i) {
      const int64_t row = samples > 1 ? i * (n - 1) / (samples - 1) : 0;
      store.feature({uint32_t(s), uint32_t(row), 0}, f.data());
      mix(&row, sizeof(row));
      mix(f.data(), f.size() * sizeof(float));
    }
  }
  return absl::StrFormat("%016x", h);
}

json HeaderJson(const ReferenceStore& store, const std::string& kind) {
  return {{"format", kFileFormat},
          {"version", kFileVersion},
          {"kind", kind},
          {"encoder", store.encoder_id()},
          {"feature_dim", store.dim()},
          {"entries", store.size()},
          {"shard_entries", ShardEntries(store)},
          {"feature_fingerprint", FeatureFingerprint(store)}};
}

std::string DirOf(const std::string& path) {
  const size_t slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

absl::Status ErrnoError(const std::string& what, const std::string& path) {
  const int err = errno;  // before anything below can overwrite it
  const std::string msg = absl::StrCat(what, " '", path, "': ", std::strerror(err));
  return err == ENOENT ? absl::NotFoundError(msg) : absl::InternalError(msg);
}

struct FileCloser {
  void operator()(FILE* f) const { std::fclose(f); }
};

}  // namespace

const char* AnnKinds() { return "flat, hnsw"; }

AnnIndex::AnnIndex(const ReferenceStore& store, std::string kind,
                   std::unique_ptr<faiss::Index> index, const AnnOptions& options)
    : store_(&store),
      kind_(std::move(kind)),
      index_(std::move(index)),
      ef_search_(std::max(1, options.ef_search)),
      threads_(std::max(1, options.threads)) {
  set_ef_search(options.ef_search);
  IndexStoreLayout();
}

void AnnIndex::set_ef_search(int ef) {
  ef_search_ = std::max(1, ef);
  // FAISS 1.7.3 takes the HNSW beam partly from the index's own efSearch and partly from
  // SearchParametersHNSW (measured: raising the param alone leaves recall where the member
  // puts it), so the member follows the setting and Search passes the same value as a param.
  if (auto* h = dynamic_cast<faiss::IndexHNSW*>(index_.get())) h->hnsw.efSearch = ef_search_;
}

AnnIndex::~AnnIndex() = default;

void AnnIndex::IndexStoreLayout() {
  shard_offset_.assign(1, 0);
  const size_t num_eps = store_->episodes().size();
  std::vector<uint32_t> row_episode;
  row_episode.reserve(size_t(store_->size()));
  const StoreEpisode* first = store_->episodes().data();
  for (int s = 0; s < store_->num_shards(); ++s) {
    const int64_t n = store_->shard_size(s);
    for (int64_t r = 0; r < n; ++r) {
      row_episode.push_back(uint32_t(&store_->episode({uint32_t(s), uint32_t(r), 0}) - first));
    }
    shard_offset_.push_back(shard_offset_.back() + n);
  }
  // Counting sort of global ids by episode.
  episode_begin_.assign(num_eps + 1, 0);
  for (uint32_t e : row_episode) ++episode_begin_[e + 1];
  for (size_t e = 0; e < num_eps; ++e) episode_begin_[e + 1] += episode_begin_[e];
  episode_ids_.resize(row_episode.size());
  std::vector<int64_t> next(episode_begin_.begin(), episode_begin_.end() - 1);
  for (size_t i = 0; i < row_episode.size(); ++i) {
    episode_ids_[size_t(next[row_episode[i]]++)] = int64_t(i);
  }
}

int64_t AnnIndex::FilterBitmap(const SearchFilter& f, std::vector<uint8_t>* bitmap) const {
  const std::set<std::string> excl(f.exclude_episodes.begin(), f.exclude_episodes.end());
  const std::set<std::string> tasks(f.tasks.begin(), f.tasks.end());
  const std::set<std::string> embs(f.embodiments.begin(), f.embodiments.end());
  const auto& eps = store_->episodes();
  std::vector<uint8_t> ep_ok(eps.size());
  int64_t allowed = 0;
  for (size_t e = 0; e < eps.size(); ++e) {
    ep_ok[e] = !excl.count(eps[e].id) && (tasks.empty() || tasks.count(eps[e].task)) &&
               (embs.empty() || embs.count(eps[e].embodiment));
    if (ep_ok[e]) allowed += episode_begin_[e + 1] - episode_begin_[e];
  }
  // Start from whichever side leaves fewer rows to touch: the common filter (exclude the
  // query's own episode) then costs a memset plus one episode's rows, not a pass over every row.
  const int64_t n = size();
  const bool from_all = allowed > n / 2;
  bitmap->assign(size_t((n + 7) / 8), from_all ? 0xff : 0);
  for (size_t e = 0; e < eps.size(); ++e) {
    if (bool(ep_ok[e]) == from_all) continue;
    for (int64_t j = episode_begin_[e]; j < episode_begin_[e + 1]; ++j) {
      const int64_t id = episode_ids_[size_t(j)];
      (*bitmap)[size_t(id >> 3)] ^= uint8_t(1u << (id & 7));
    }
  }
  return allowed;
}

Hit AnnIndex::ToHit(int64_t id, float score) const {
  // The shard whose [offset, next offset) range holds `id`.
  const auto it = std::upper_bound(shard_offset_.begin(), shard_offset_.end(), id) - 1;
  const auto shard = uint32_t(it - shard_offset_.begin());
  return {shard, uint32_t(id - *it), score};
}

absl::StatusOr<std::unique_ptr<AnnIndex>> AnnIndex::Build(const ReferenceStore& store,
                                                          const AnnOptions& o) {
  if (!KnownKind(o.kind)) {
    return absl::InvalidArgumentError(
        absl::StrCat("unknown ANN index kind '", o.kind, "' (known: ", AnnKinds(), ")"));
  }
  if (o.hnsw_m < 2 || o.hnsw_m > 512 || o.ef_construction < 1) {
    return absl::InvalidArgumentError("AnnIndex: need 2 <= hnsw_m <= 512 and ef_construction >= 1");
  }
  // HNSW stores neighbours as 32-bit ints.
  if (store.size() >= (int64_t{1} << 31) - 1) {
    return absl::InvalidArgumentError("AnnIndex: the store has too many entries for FAISS HNSW");
  }
  std::unique_ptr<faiss::Index> index;
  ScopedOmpThreads omp(o.build_threads);
  VICX_RETURN_IF_ERROR(Guard("AnnIndex::Build", [&]() -> absl::Status {
    const int d = store.dim();
    if (o.kind == "flat") {
      index = std::make_unique<faiss::IndexFlatIP>(d);
    } else {
      auto h = std::make_unique<faiss::IndexHNSWFlat>(d, o.hnsw_m, faiss::METRIC_INNER_PRODUCT);
      h->hnsw.efConstruction = o.ef_construction;
      index = std::move(h);
    }
    std::vector<float> chunk;
    for (int s = 0; s < store.num_shards(); ++s) {
      const int64_t n = store.shard_size(s);
      for (int64_t r0 = 0; r0 < n; r0 += kAddChunk) {
        const int64_t nb = std::min(kAddChunk, n - r0);
        chunk.resize(size_t(nb) * size_t(d));
        for (int64_t i = 0; i < nb; ++i) {
          store.feature({uint32_t(s), uint32_t(r0 + i), 0}, chunk.data() + size_t(i) * size_t(d));
        }
        index->add(FaissId(nb), chunk.data());
      }
    }
    return absl::OkStatus();
  }));
  return std::unique_ptr<AnnIndex>(new AnnIndex(store, o.kind, std::move(index), o));
}

absl::Status AnnIndex::Search(const float* queries, int nq, int k, const SearchFilter& filter,
                              std::vector<std::vector<Hit>>* out) const {
  if (nq < 0 || k < 0) return absl::InvalidArgumentError("AnnIndex::Search: nq and k must be >= 0");
  if (k > kMaxK) return absl::InvalidArgumentError("AnnIndex::Search: k must be <= 1024");
  out->assign(size_t(nq), {});
  if (nq == 0 || k == 0) return absl::OkStatus();
  if (queries == nullptr) return absl::InvalidArgumentError("AnnIndex::Search: no queries");
  const int64_t n = size();
  const bool filtered =
      !filter.exclude_episodes.empty() || !filter.tasks.empty() || !filter.embodiments.empty();

  // The filter as a bitmap over global ids (FAISS 1.7.3 honours IDSelector in both kinds).
  std::vector<uint8_t> bitmap;
  const int64_t allowed = filtered ? FilterBitmap(filter, &bitmap) : n;
  auto is_allowed = [&](int64_t id) { return (bitmap[size_t(id >> 3)] >> (id & 7)) & 1; };
  if (allowed == 0) return absl::OkStatus();

  std::vector<float> scores(size_t(nq) * size_t(k));
  std::vector<FaissId> ids(size_t(nq) * size_t(k));
  {
    ScopedOmpThreads omp(threads_);
    VICX_RETURN_IF_ERROR(Guard("AnnIndex::Search", [&]() -> absl::Status {
      faiss::IDSelectorBitmap sel(bitmap.size(), bitmap.data());
      faiss::SearchParametersHNSW hnsw_params;
      faiss::SearchParameters flat_params;
      faiss::SearchParameters* params = nullptr;
      if (kind_ == "hnsw") {
        hnsw_params.efSearch = std::max(ef_search_, k);
        params = &hnsw_params;
      } else if (filtered) {
        params = &flat_params;
      }
      if (filtered) params->sel = &sel;
      index_->search(FaissId(nq), queries, FaissId(k), scores.data(), ids.data(), params);
      return absl::OkStatus();
    }));
  }

  const int64_t expected = std::min<int64_t>(k, allowed);
  std::vector<int> short_queries;
  for (int qi = 0; qi < nq; ++qi) {
    auto& hits = (*out)[size_t(qi)];
    for (int j = 0; j < k; ++j) {
      const FaissId id = ids[size_t(qi) * size_t(k) + size_t(j)];
      if (id < 0 || id >= n) continue;  // FAISS pads with -1 when it found fewer than k
      // Checked again here so that a filtered entry can never leak out, whatever FAISS does.
      if (filtered && !is_allowed(int64_t(id))) continue;
      hits.push_back(ToHit(int64_t(id), scores[size_t(qi) * size_t(k) + size_t(j)]));
    }
    std::sort(hits.begin(), hits.end(), [](const Hit& a, const Hit& b) {
      if (a.score != b.score) return a.score > b.score;
      return a.shard != b.shard ? a.shard < b.shard : a.row < b.row;
    });
    if (int64_t(hits.size()) < expected) short_queries.push_back(qi);
  }
  if (short_queries.empty()) return absl::OkStatus();

  // A selective filter can leave the HNSW beam without enough allowed entries: answer those
  // queries exactly rather than return fewer hits than the store holds.
  const int d = store_->dim();
  std::vector<float> redo(short_queries.size() * size_t(d));
  for (size_t i = 0; i < short_queries.size(); ++i) {
    std::memcpy(redo.data() + i * size_t(d), queries + size_t(short_queries[i]) * size_t(d),
                size_t(d) * sizeof(float));
  }
  std::vector<std::vector<Hit>> exact;
  VICX_RETURN_IF_ERROR(
      store_->Search(redo.data(), int(short_queries.size()), k, filter, &exact, threads_));
  for (size_t i = 0; i < short_queries.size(); ++i) {
    (*out)[size_t(short_queries[i])] = std::move(exact[i]);
  }
  return absl::OkStatus();
}

absl::Status AnnIndex::Save(const std::string& path) const {
  static std::atomic<uint64_t> counter{0};
  const std::string tmp = absl::StrCat(path, ".tmp-", ::getpid(), "-", counter++);
  // The FAISS payload is serialised in memory first so that its size and sha256 go into the
  // header: Load then refuses a damaged file before FAISS parses it (FAISS's reader leaks
  // and can misbehave on corrupt input).
  faiss::VectorIOWriter payload;
  VICX_RETURN_IF_ERROR(Guard("AnnIndex::Save", [&]() -> absl::Status {
    faiss::write_index(index_.get(), &payload);
    return absl::OkStatus();
  }));
  const absl::string_view bytes(reinterpret_cast<const char*>(payload.data.data()),
                                payload.data.size());
  json hj = HeaderJson(*store_, kind_);
  hj["payload_size"] = bytes.size();
  hj["payload_sha256"] = Sha256Hex(bytes);
  const std::string header = hj.dump();
  FILE* f = std::fopen(tmp.c_str(), "wbe");
  if (f == nullptr) return ErrnoError("cannot create", tmp);
  absl::Status st = Guard("AnnIndex::Save", [&]() -> absl::Status {
    const auto len = uint32_t(header.size());
    if (std::fwrite(kFileMagic, 1, 8, f) != 8 || std::fwrite(&len, 4, 1, f) != 1 ||
        std::fwrite(header.data(), 1, header.size(), f) != header.size() ||
        std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size()) {
      return ErrnoError("cannot write", tmp);
    }
    if (std::fflush(f) != 0 || ::fsync(::fileno(f)) != 0) return ErrnoError("cannot write", tmp);
    return absl::OkStatus();
  });
  if (std::fclose(f) != 0 && st.ok()) st = ErrnoError("cannot write", tmp);
  if (st.ok() && std::rename(tmp.c_str(), path.c_str()) != 0) {
    st = ErrnoError(absl::StrCat("cannot rename '", tmp, "' to"), path);
  }
  if (!st.ok()) {
    ::unlink(tmp.c_str());
    return st;
  }
  // The rename is durable only once the directory entry is.
  const int dfd = ::open(DirOf(path).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<AnnIndex>> AnnIndex::Load(const std::string& path,
                                                         const ReferenceStore& store,
                                                         const AnnOptions& options) {
  FILE* f = std::fopen(path.c_str(), "rbe");
  if (f == nullptr) return ErrnoError("cannot open ANN index", path);
  std::unique_ptr<FILE, FileCloser> closer(f);
  auto bad = [&](const std::string& what) {
    return absl::DataLossError(absl::StrCat("ANN index '", path, "': ", what));
  };
  char magic[8];
  uint32_t len = 0;
  if (std::fread(magic, 1, 8, f) != 8 || std::memcmp(magic, kFileMagic, 8) != 0) {
    return bad("not a VICX ANN index file");
  }
  if (std::fread(&len, 4, 1, f) != 1 || len == 0 || len > kMaxHeaderBytes) {
    return bad("truncated or oversized header");
  }
  std::string text(len, '\0');
  if (std::fread(text.data(), 1, len, f) != len) return bad("truncated header");
  const json h = json::parse(text, nullptr, false);
  if (h.is_discarded() || !h.is_object()) return bad("header is not a JSON object");
  std::string kind, encoder, fingerprint, payload_sha;
  uint64_t payload_size = 0;
  int64_t entries = 0;
  int dim = 0;
  std::vector<int64_t> shard_entries;
  try {
    if (h.at("format") != kFileFormat) return bad("header format is not 'vicx-ann'");
    if (h.at("version") != kFileVersion) {
      return absl::FailedPreconditionError(
          absl::StrCat("ANN index '", path, "': unsupported version ", h.at("version").dump()));
    }
    kind = h.at("kind").get<std::string>();
    encoder = h.at("encoder").get<std::string>();
    entries = h.at("entries").get<int64_t>();
    dim = h.at("feature_dim").get<int>();
    shard_entries = h.at("shard_entries").get<std::vector<int64_t>>();
    fingerprint = h.at("feature_fingerprint").get<std::string>();
    payload_size = h.at("payload_size").get<uint64_t>();
    payload_sha = h.at("payload_sha256").get<std::string>();
  } catch (const json::exception&) {
    return bad(
        "header lacks kind, encoder, entries, feature_dim, shard_entries, feature_fingerprint, "
        "payload_size or payload_sha256");
  }
  if (!KnownKind(kind)) return bad(absl::StrCat("unknown kind '", kind, "'"));
  if (entries != store.size() || encoder != store.encoder_id() || dim != store.dim() ||
      shard_entries != ShardEntries(store)) {
    return absl::FailedPreconditionError(absl::StrCat(
        "ANN index '", path, "' was built for a store with ", entries, " entries in ",
        shard_entries.size(), " shards, encoder '", encoder, "' and feature dim ", dim,
        "; this store has ", store.size(), " entries in ", store.num_shards(), " shards, encoder '",
        store.encoder_id(), "' and feature dim ", store.dim(), ": rebuild the index"));
  }
  if (fingerprint != FeatureFingerprint(store)) {
    return absl::FailedPreconditionError(absl::StrCat(
        "ANN index '", path, "' was built for a store of the same size and encoder but other ",
        "features (fingerprint ", fingerprint, ", this store's ", FeatureFingerprint(store),
        "): rebuild the index"));
  }
  // Bounded by the features it indexes (HNSW adds the graph): a header cannot ask for more.
  if (payload_size > uint64_t(store.size()) * uint64_t(store.dim()) * 8 + (uint64_t{64} << 20)) {
    return bad("payload_size is implausibly large for this store");
  }
  faiss::VectorIOReader reader;
  reader.data.resize(payload_size);
  if (payload_size > 0 && std::fread(reader.data.data(), 1, payload_size, f) != payload_size) {
    return bad("truncated FAISS payload");
  }
  if (std::fgetc(f) != EOF) return bad("trailing bytes after the FAISS payload");
  if (Sha256Hex(absl::string_view(reinterpret_cast<const char*>(reader.data.data()),
                                  payload_size)) != payload_sha) {
    return bad("the FAISS payload fails its sha256 check");
  }
  std::unique_ptr<faiss::Index> index;
  VICX_RETURN_IF_ERROR(Guard("AnnIndex::Load", [&]() -> absl::Status {
    index.reset(faiss::read_index(&reader));
    return absl::OkStatus();
  }));
  const bool kind_ok = kind == "flat" ? dynamic_cast<faiss::IndexFlatIP*>(index.get()) != nullptr
                                      : dynamic_cast<faiss::IndexHNSWFlat*>(index.get()) != nullptr;
  if (!kind_ok || index->metric_type != faiss::METRIC_INNER_PRODUCT) {
    return bad(absl::StrCat("the FAISS index is not an inner-product '", kind, "' index"));
  }
  if (index->d != store.dim() || int64_t(index->ntotal) != store.size()) {
    return bad("the FAISS index does not match its header");
  }
  return std::unique_ptr<AnnIndex>(new AnnIndex(store, kind, std::move(index), options));
}

SearchFn AnnIndex::AsSearchFn() const {
  return [this](const float* q, int nq, int k, const SearchFilter& f,
                std::vector<std::vector<Hit>>* out, int) { return Search(q, nq, k, f, out); };
}

}  // namespace vicx
