// Approximate nearest-neighbour search over a ReferenceStore, on FAISS (Debian's 1.7.3).
//
// One FAISS index holds every shard's features under a global row id (the shards' rows in
// order), so results map back to the same (shard, row) Hits the exact search returns and the
// store stays the source of states, episodes and frames. Kinds:
//   "flat"  faiss::IndexFlatIP: exact, the FAISS baseline the store's own GEMM is compared to
//   "hnsw"  faiss::IndexHNSWFlat (inner product): approximate, sub-millisecond queries
// An HNSW build takes about a minute per 200k entries (efConstruction 200), so an index can be
// saved next to the store and loaded by a server; the file records which store it was built
// from (entry counts per shard, encoder, dim, a fingerprint of sampled features) and Load
// refuses another.
//
// FAISS runs its loops on OpenMP. Every call here sets the calling thread's OpenMP thread count
// to the configured value and restores it afterwards, because on this machine 2 OpenMP threads
// can be 20x slower than 1 (see the spec's measured figures). FAISS throws; nothing escapes
// this class as an exception, every failure is an absl::Status.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/data/store.h"

namespace faiss {
struct Index;
}  // namespace faiss

namespace vicx {

// The HNSW beam width vicx-server searches with by default (--ann-ef-search): recall@5 >= 0.95
// on the default store at about 0.1 ms a query.
inline constexpr int kServingEfSearch = 128;

struct AnnOptions {
  std::string kind = "hnsw";  // "flat" or "hnsw"
  int hnsw_m = 32;            // graph degree (build time only)
  // Build-time beam width. FAISS's default of 40 tops out near recall@5 0.70 on stores of
  // near-duplicate frame chains (what expert videos are); 200 reaches >= 0.95 at 200k entries
  // (tests/bench/retrieval_speed_bench.cc), at about 4x the build time.
  int ef_construction = 200;
  int ef_search = 64;     // query-time beam width; raised to k when smaller
  int threads = 1;        // OpenMP threads for searches (and the exact fallback)
  int build_threads = 1;  // OpenMP threads while adding vectors
};

class AnnIndex {
 public:
  // Copies the store's features (as fp32) into a new FAISS index. The store must outlive the
  // index: hits are resolved, filters evaluated and the exact fallback run against it.
  static absl::StatusOr<std::unique_ptr<AnnIndex>> Build(const ReferenceStore& store,
                                                         const AnnOptions& options);

  // Reads an index written by Save. Refuses (FailedPrecondition) a file built from a store
  // with another entry count, shard layout, feature dim or encoder id. The kind and the build
  // parameters come from the file; `options` supplies ef_search and the thread counts.
  static absl::StatusOr<std::unique_ptr<AnnIndex>> Load(const std::string& path,
                                                        const ReferenceStore& store,
                                                        const AnnOptions& options = {});

  ~AnnIndex();

  // Writes the index atomically (temp file in the same directory, fsync, rename).
  absl::Status Save(const std::string& path) const;

  // Top-k by inner product for `nq` L2-normalised queries ([nq x dim]), with the semantics of
  // ReferenceStore::Search: hits sorted by score (ties by shard, row), filtered entries never
  // returned, fewer than k hits only when the filter leaves fewer entries. A query for which
  // the approximate search finds fewer hits than that (a selective filter can starve the HNSW
  // beam) is answered by the store's exact search instead. Safe to call concurrently.
  absl::Status Search(const float* queries, int nq, int k, const SearchFilter& filter,
                      std::vector<std::vector<Hit>>* out) const;

  // This index as the translator's reference search (core/translator/translator.h). The index must
  // outlive the function; searches use the index's thread setting, not the translator's.
  SearchFn AsSearchFn() const;

  const std::string& kind() const { return kind_; }
  int64_t size() const { return int64_t(shard_offset_.back()); }
  int ef_search() const { return ef_search_; }
  // HNSW beam width for later searches (raised to k per search). Not safe while a Search runs
  // on another thread: FAISS 1.7.3 reads part of it from the index itself.
  void set_ef_search(int ef);
  void set_threads(int threads) { threads_ = threads < 1 ? 1 : threads; }

 private:
  AnnIndex(const ReferenceStore& store, std::string kind, std::unique_ptr<faiss::Index> index,
           const AnnOptions& options);
  // Fills the shard offsets and the ids-by-episode table from the store.
  void IndexStoreLayout();
  // Sets bit `id` of `bitmap` for every global id the filter allows; returns their count.
  int64_t FilterBitmap(const SearchFilter& filter, std::vector<uint8_t>* bitmap) const;
  Hit ToHit(int64_t id, float score) const;

  const ReferenceStore* store_;
  std::string kind_;
  std::unique_ptr<faiss::Index> index_;
  int ef_search_, threads_;
  std::vector<int64_t> shard_offset_;   // global id of each shard's row 0, then the total
  std::vector<int64_t> episode_begin_;  // episode e's ids are episode_ids_[begin[e], begin[e+1])
  std::vector<int64_t> episode_ids_;    // global ids grouped by episode, for filters
};

// The known kinds, for flag help: "flat, hnsw".
const char* AnnKinds();

}  // namespace vicx
