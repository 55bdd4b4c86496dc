// Random weights for a table of convolutions ({name, in, out, kernel, ...} each, as the learned
// networks' headers list them) in torch's layout: "<name>.weight" [out, in, k, k] uniform in
// +-1/sqrt(fan-in), "<name>.bias" [out] in +-0.1. What the tests of every folder load instead of
// trained weights.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "core/base/rng.h"
#include "core/base/safetensors.h"

namespace vicx::testing {

template <typename Conv>
std::vector<NamedTensor> RandomConvWeights(const std::vector<Conv>& layers, uint64_t seed) {
  Rng rng(seed);
  std::vector<NamedTensor> t;
  for (const Conv& c : layers) {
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

}  // namespace vicx::testing
