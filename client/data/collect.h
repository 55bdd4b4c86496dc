// `vicx collect`: the expert dataset, rolled out by parallel worker processes.
//
// The plan (tasks x episode counts, seeds, embodiments, camera, resolution) is written to
// OUT/collect.json first; every episode is committed atomically (see core/data/dataset.h). Running
// the same command again resumes: committed episodes are skipped, half-written ones are
// discarded and redone. A different plan for the same directory is refused.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"

namespace vicx {

// Largest frame side the tools render (the paper's 704 x 1280 fits).
inline constexpr int kMaxFrameSide = 2048;

struct CollectOptions {
  std::string out_dir;
  // task -> number of episodes; the default is the paper's training split plus the task-free
  // calibration sweep that lets the reference pool cover the evaluation tasks' workspace
  // (sim/tasks/workspace_sweep.cc says why).
  std::vector<std::pair<std::string, int64_t>> tasks = {
      {"reach", 950}, {"drawer-open", 200}, {"basketball", 200}, {"workspace-sweep", 200}};
  // One arm, or several comma-separated: then each seed's rollout is collected in each of them,
  // and since every arm of ours has the same physics, those episodes are exact cross-arm pairs
  // (the same states, frame for frame, in different looks).
  std::string embodiment = "canonical";
  uint64_t seed_start = 0;
  int width = 224;
  int height = 224;
  std::string camera = "corner4";
  bool rgb = false;
  // Each frame's exact robot mask from the renderer (mask/%06d.png): what tells a dark arm from
  // the black around it in the arm-only frame.
  bool masks = true;
  std::string scene_dir;
  // Not part of the plan: they change how, not what, is collected.
  // workers > 1 forks worker processes; the calling process must not have created a GL context
  // (Mesa's rasteriser threads do not survive fork), which the `vicx` tool never does.
  int workers = 1;
  std::string gl = "osmesa";
  int64_t max_new_episodes = -1;  // stop after this many new episodes (-1: all)
  bool progress = true;
};

struct CollectSummary {
  int64_t planned = 0;
  int64_t already_done = 0;
  int64_t collected = 0;         // in this run
  int64_t frames_collected = 0;  // in this run
  int64_t failures = 0;          // episodes in the dataset whose expert did not succeed
  int64_t total_frames = 0;      // in the whole dataset
  double seconds = 0;
  bool complete = false;  // every planned episode is committed and the manifest written
};

// Parses "reach:950,drawer-open:200" (a task without ":N" gets `default_count`).
absl::StatusOr<std::vector<std::pair<std::string, int64_t>>> ParseTaskCounts(
    const std::string& spec, int64_t default_count);

absl::StatusOr<CollectSummary> RunCollect(const CollectOptions& options);

}  // namespace vicx
