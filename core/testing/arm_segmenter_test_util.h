// Random weights for the arm segmenter (core/segmenter/arm_segmenter.h) in its file's layout, so
// that tests of every folder can load a segmenter without training one.
#pragma once

#include <iterator>
#include <string>
#include <vector>

#include "core/base/file_util.h"
#include "core/base/safetensors.h"
#include "core/segmenter/arm_segmenter.h"
#include "core/testing/conv_weights_test_util.h"

namespace vicx::testing {

inline std::vector<NamedTensor> ArmSegmenterRandomWeights(uint64_t seed) {
  std::vector<ArmSegmenterConv> layers(std::begin(kArmSegmenterEncoder),
                                       std::end(kArmSegmenterEncoder));
  layers.insert(layers.end(), {kArmSegmenterDec2, kArmSegmenterDec1, kArmSegmenterHead});
  return RandomConvWeights(layers, seed);
}

// Writes random weights as DIR/segmenter.safetensors (DIR is created) and returns DIR.
inline std::string WriteArmSegmenterRandomWeights(const std::string& dir, uint64_t seed) {
  (void)MakeDirs(dir);
  (void)WriteSafetensors(JoinPath(dir, kArmSegmenterWeightsFile), ArmSegmenterRandomWeights(seed),
                         {{"format", kArmSegmenterFormat}});
  return dir;
}

}  // namespace vicx::testing
