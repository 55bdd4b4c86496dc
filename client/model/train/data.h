// Training windows for V2T-ICON, drawn from a reference store held in memory.
//
// Every row of the store becomes a training frame: its model image vector, its normalised state
// and its top-N references. References come from other episodes only (a frame's nearest
// neighbours in its own episode are its adjacent frames, and learning to copy them teaches
// nothing), so the neighbour table is built by one filtered search per episode; it costs tens
// of seconds on a full store, so it is cached in the output directory keyed by the store
// manifest's sha256 and N. Windows are T consecutive frames of one episode, drawn uniformly
// over all windows of the store (episodes weighted by their number of windows). No LibTorch
// here: batches are plain float buffers that the trainer wraps as tensors.
//
// Augmented views: stores of the same rollouts seen otherwise, either the same dataset with the
// arm grown or shrunk before encoding (`vicx index build --arm-morph R`) or the same rollouts
// rendered in other arms (`vicx collect --embodiment canonical,family:...`, indexed with
// `--embodiment family:K`). A window drawn from a view takes its query images from the view and
// its references from the main store, retrieved with the view's own global features, so the
// model sees what another arm really gets back from the canonical pool, not the references of
// the canonical frame. A view may cover only some of the main store's rollouts; its windows are
// drawn from those it covers.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/rng.h"
#include "core/data/store.h"

namespace vicx::train {

inline constexpr char kNeighboursFile[] = "neighbours.bin";

struct TrainingData {
  int image_dim = 0;
  int max_refs = 0;  // N: neighbour slots per row
  int64_t rows = 0;
  std::vector<float> images;        // [rows x image_dim]
  std::vector<float> states;        // [rows x 4], normalised with the store's bounds
  std::vector<uint32_t> episode;    // [rows] index into the store's episode table
  std::vector<uint32_t> frame;      // [rows]
  std::vector<int32_t> neighbours;  // [rows x max_refs] row ids, best first; -1: no neighbour
  // Runs of consecutive frames of one episode, as row ids in frame order (an episode is one
  // run unless frames are missing from the store).
  std::vector<std::vector<int64_t>> sequences;
  int num_episodes = 0;  // episodes with at least one row

  struct View {
    std::string store_dir;
    int arm_morph = 0;
    std::vector<std::string> embodiments;  // the arms its episodes show, sorted
    std::vector<int32_t> row_of;           // [main rows] its row for that main row, -1: none
    std::vector<int64_t> main_row;         // [view rows] the main row each stands for
    std::vector<float> images;             // [view rows x image_dim]
    std::vector<int32_t> neighbours;       // [view rows x max_refs] rows of the main store
    // [view rows x max_refs] view rows of its other episodes: the arm's own pool. Empty unless
    // DataOptions::own_refs.
    std::vector<int32_t> own_neighbours;
    int64_t rows() const { return int64_t(main_row.size()); }  // main-store rows it covers
  };
  std::vector<View> views;
};

struct DataOptions {
  int max_refs = 5;
  std::string cache_dir;  // where neighbours.bin lives; empty: no cache
  int threads = 2;
  bool progress = false;
  // Also find each view row's neighbours among the view's own other episodes, so that a
  // window can take its references from the query arm's own pool.
  bool own_refs = false;
};

// Reads every row of `store` (opened from `store_dir`) and its neighbour table (from the cache
// when its key matches, else computed and cached).
absl::StatusOr<TrainingData> LoadTrainingData(const ReferenceStore& store,
                                              const std::string& store_dir,
                                              const DataOptions& options);

// Adds an augmented view from `view_dir`: a store of the same encoder holding rollouts of the
// main store (the same task and seed, in any arm; its states must equal the main store's frame
// by frame). Rows of rollouts the main store lacks are left out. A row's references never come
// from the main-store episode it stands for, nor, in its own pool, from its own episode. Its
// neighbour tables are cached as neighbours-view<i>.bin and neighbours-view<i>-own.bin, keyed by
// both manifests and N.
absl::Status AddAugmentedView(const ReferenceStore& store, const std::string& store_dir,
                              const std::string& view_dir, const DataOptions& options,
                              TrainingData* data);

// The neighbour-cache key: the store manifest's sha256 and N.
absl::StatusOr<std::string> NeighbourCacheKey(const std::string& store_dir, int max_refs);

// Shifted windows: every query and reference image of the window moved by the same (dy, dx)
// cells of the encoder's grid, as if the camera had moved. A shifted frame's state is no longer
// a function of its image alone, but its references, shifted with it, still pair images with
// states: such a window is solved by reading the references, which is what in-context
// calibration is for. Needs an encoder whose global feature is a grid of the patch grid's size.
struct ShiftOptions {
  double prob = 0;    // chance a window is shifted
  int max_cells = 0;  // |dy|, |dx| <= max_cells, not both 0
  int grid_h = 0, grid_w = 0, patch_dim = 0, global_dim = 0;
};

// Moves one image vector (patch grid, then global grid) by (dy, dx) cells: patches fill with
// zeros (no arm), the global grid with its background level, then it is centred and
// L2-normalised again as the encoder leaves it.
void ShiftImageVector(const ShiftOptions& s, int dy, int dx, float* v);

// One batch, laid out as the model's inputs (row-major, batch first).
struct Batch {
  int batch = 0, window = 0, refs = 0, image_dim = 0;
  std::vector<float> query;        // [B, T, D]
  std::vector<float> ref_image;    // [B, T, N, D]; slots j >= num_valid hold zeros
  std::vector<float> ref_state;    // [B, T, N, 4]
  std::vector<int64_t> num_valid;  // [B, T]
  std::vector<float> target;       // [B, T, 4] normalised states
};

class WindowSampler {
 public:
  // `full_refs_prob`: the chance that a window uses all N references; otherwise its number of
  // references is uniform in 0..N-1 (the same for all its frames, capped per frame by how many
  // neighbours the frame has), so that the model learns to work with little or no context.
  // `view_prob`: the chance that a window is drawn from one of data.views (chosen uniformly);
  // `own_refs_prob`: the chance that such a window takes its references from the view's own
  // pool (its arm, other episodes) rather than from the main store; needs own_neighbours.
  WindowSampler(const TrainingData& data, int window, double full_refs_prob, uint64_t seed,
                double view_prob = 0, const ShiftOptions& shift = {}, double own_refs_prob = 0);

  int64_t num_windows() const { return main_.total; }
  int usable_sequences() const { return int(main_.runs.size()); }
  int skipped_sequences() const { return skipped_; }  // shorter than the window
  int64_t view_windows(size_t view) const { return views_[view].total; }

  void Sample(int batch, Batch* out);

  // The sampler's position in its random stream, for checkpoints.
  std::array<uint64_t, 4> rng_state() const;
  void set_rng_state(const std::array<uint64_t, 4>& s);

 private:
  const TrainingData& data_;
  int window_;
  double full_refs_prob_, view_prob_, own_refs_prob_;
  ShiftOptions shift_;
  Rng rng_;
  // Runs of rows (main-store row ids in frame order) at least a window long, and their
  // cumulative window counts (size runs + 1): one table for the main store, one per view.
  struct Windows {
    std::vector<std::vector<int64_t>> runs;
    std::vector<int64_t> cum{0};
    int64_t total = 0;
    void Add(std::vector<int64_t> run, int window);
  };
  Windows main_;
  std::vector<Windows> views_;
  int skipped_ = 0;
};

}  // namespace vicx::train
