// Building reference stores from expert datasets (`vicx index build` / `vicx index add`).
//
// Every arm-only frame of the chosen episodes is encoded by the frozen encoder and stored with
// its robot state, episode and frame index. Whole episodes go to one shard each, balanced by
// frame count, so leave-one-episode-out filters and shard merges stay simple.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "core/data/store.h"

namespace vicx {

inline constexpr int kDefaultArmMaskSize = 224;

struct StoreBuildOptions {
  std::string encoder = "silhouette";
  int shards = 1;
  FeatureDtype dtype = FeatureDtype::kF32;
  std::vector<std::string> tasks;        // empty: all tasks of the dataset
  std::vector<std::string> embodiments;  // empty: every arm of the dataset
  bool include_failures = false;  // episodes whose expert did not succeed are skipped by default
  int arm_morph = 0;              // grow (> 0) / shrink (< 0) the arm by this many pixels first
  // Side of the square grid each entry's arm mask is kept on (core/encoders/arm_mask.h), for the
  // context gate's re-ranking; 0 keeps none. Adding to a store uses the store's grid.
  int arm_mask_size = kDefaultArmMaskSize;
  int threads = 2;
  bool progress = true;
};

// Encodes `dataset_dir` into a new store at `store_dir` (which must not exist).
absl::Status BuildStore(const std::string& dataset_dir, const std::string& store_dir,
                        const StoreBuildOptions& options);

// Encodes the episodes of `dataset_dir` not yet in the store (with the store's own encoder)
// and appends them as one new shard. Returns the number of episodes added.
absl::StatusOr<int> AddToStore(const std::string& store_dir, const std::string& dataset_dir,
                               const StoreBuildOptions& options);

}  // namespace vicx
