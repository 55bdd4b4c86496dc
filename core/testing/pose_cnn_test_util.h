// Random weights for the pose encoder (core/encoders/pose_cnn.h) in its file's layout, so that
// tests of every folder can build a learned-encoder store without training one.
#pragma once

#include <cmath>
#include <iterator>
#include <string>
#include <vector>

#include "core/base/file_util.h"
#include "core/base/rng.h"
#include "core/base/safetensors.h"
#include "core/encoders/pose_cnn.h"
#include "core/testing/conv_weights_test_util.h"

namespace vicx::testing {

inline std::vector<NamedTensor> PoseCnnRandomWeights(uint64_t seed) {
  std::vector<PoseCnnConv> layers(std::begin(kPoseCnnDown), std::end(kPoseCnnDown));
  layers.push_back(kPoseCnnUp);
  layers.push_back(kPoseCnnHead);
  return RandomConvWeights(layers, seed);
}

// Writes random weights as DIR/pose-cnn/encoder.safetensors (the search path's layout) and
// returns the file's path.
inline std::string WritePoseCnnRandomWeights(const std::string& dir, uint64_t seed) {
  const std::string sub = dir + "/" + kPoseCnnName;
  std::string path = sub + "/encoder.safetensors";
  if (MakeDirs(sub).ok() && WriteSafetensors(path, PoseCnnRandomWeights(seed), {}).ok())
    return path;
  return "";
}

}  // namespace vicx::testing
