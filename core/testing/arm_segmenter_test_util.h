// Random weights for the arm segmenter (core/segmenter/arm_segmenter.h) in its file's layout, so
// that tests of every folder can load a segmenter without training one.
#pragma once

#include <cmath>
#include <iterator>
#include <string>
#include <vector>

#include "core/base/file_util.h"
#include "core/base/rng.h"
#include "core/base/safetensors.h"
#include "core/segmenter/arm_segmenter.h"

namespace vicx::testing {

inline std::vector<NamedTensor> ArmSegmenterRandomWeights(uint64_t seed) {
  Rng rng(seed);
  std::vector<NamedTensor> t;
  std::vector<ArmSegmenterConv> layers(std::begin(kArmSegmenterEncoder),
                                       std::end(kArmSegmenterEncoder));
  layers.insert(layers.end(), {kArmSegmenterDec2, kArmSegmenterDec1, kArmSegmenterHead});
  for (const ArmSegmenterConv& c : layers) {
    const double scale = 1.0 / std::sqrt(double(c.in * c.kernel * c.kernel));
    NamedTensor w{std::string(c.name) + ".weight", {c.out, c.in, c.kernel, c.kernel}, {}};
    for (int i = 0; i < c.out * c.in * c.kernel * c.kernel; ++i)
      w.data.push_back(float(rng.Uniform(-scale, scale)));
    NamedTensor b{std::string(c.name) + ".bias", {c.out}, {}};
    for (int i = 0; i < c.out; ++i) b.data.push_back(float(rng.Uniform(-0.1, 0.1)));
    t.push_back(std::move(w));
    t.push_back(std::move(b));
  }
  return t;
}

// Writes random weights as DIR/segmenter.safetensors (DIR is created) and returns DIR.
inline std::string WriteArmSegmenterRandomWeights(const std::string& dir, uint64_t seed) {
  (void)MakeDirs(dir);
  (void)WriteSafetensors(JoinPath(dir, kArmSegmenterWeightsFile), ArmSegmenterRandomWeights(seed),
                         {{"format", kArmSegmenterFormat}});
  return dir;
}

}  // namespace vicx::testing
