// `vicx demo`: one expert episode per task, written as a video of RGB beside arm-only frames.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace vicx {

struct DemoOptions {
  std::string out_dir = "out/demo";
  std::vector<std::string> tasks;  // empty: all tasks
  std::vector<std::string> embodiments = {"canonical"};
  uint64_t seed = 0;
  int width = 224;
  int height = 224;
  std::string camera = "corner4";
  std::string gl = "osmesa";
  std::string scene_dir;
};

struct DemoRow {
  std::string task, embodiment, video, strip;
  bool success = false;
  int steps = 0;
};

// Writes OUT/<task>-<embodiment>.mp4 and a PNG contact strip (every 10th frame) per episode.
absl::StatusOr<std::vector<DemoRow>> RunDemo(const DemoOptions& options);

}  // namespace vicx
