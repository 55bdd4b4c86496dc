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

namespace vicx::testing {

inline std::vector<NamedTensor> PoseCnnRandomWeights(uint64_t seed) {
  Rng rng(seed);
  std::vector<NamedTensor> t;
  std::vector<PoseCnnConv> layers(std::begin(kPoseCnnDown), std::end(kPoseCnnDown));
  layers.push_back(kPoseCnnUp);
  layers.push_back(kPoseCnnHead);
  for (const PoseCnnConv& c : layers) {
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
