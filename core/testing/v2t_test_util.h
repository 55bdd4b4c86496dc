// Test helpers shared by the engine, translator and evaluation tests: V2T-ICON weights of the
// right shapes with random values, and a model directory written the way vicx-train writes it.
#pragma once

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "core/base/file_util.h"
#include "core/base/safetensors.h"
#include "core/base/sha256.h"
#include "core/v2t/model.h"

namespace vicx::testing {

// Every tensor ExpectedTensors(a) lists, with LayerNorms near 1, small biases and matrices
// scaled by 1/sqrt(fan-in), so that activations stay in a sane range through the blocks.
inline std::vector<NamedTensor> RandomTensors(const v2t::Architecture& a, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<NamedTensor> out;
  for (const auto& [name, shape] : v2t::ExpectedTensors(a)) {
    NamedTensor t{name, shape, {}};
    int64_t n = 1;
    for (int64_t d : shape) n *= d;
    t.data.resize(static_cast<size_t>(n));
    const bool is_norm =
        name.find("ln") != std::string::npos || name.find("norm") != std::string::npos;
    const bool is_bias = name.size() > 5 && name.substr(name.size() - 5) == ".bias";
    for (float& v : t.data) {
      if (is_bias) {
        v = 0.1f * u(rng);
      } else if (is_norm) {
        v = 1.0f + 0.2f * u(rng);
      } else {
        v = 1.5f * u(rng) / std::sqrt(float(shape[1]));
      }
    }
    out.push_back(std::move(t));
  }
  return out;
}

// A tiny transformer (hidden 16, 1 + 1 blocks, 2 rounds) over image vectors of `image_dim`:
// fast, but the real window (25) and context size (5).
inline v2t::Architecture TinyArch(int image_dim) {
  v2t::Architecture a;
  a.hidden = 16;
  a.heads = 2;
  a.ref_layers = 1;
  a.temp_layers = 1;
  a.rounds = 2;
  a.mlp_ratio = 2;
  a.window = 25;
  a.max_refs = 5;
  a.image_dim = image_dim;
  return a;
}

// DIR/model.safetensors + DIR/model.json recording the weights' size and sha256.
inline absl::Status WriteModelDir(const std::string& dir, v2t::ModelMeta meta,
                                  const std::vector<NamedTensor>& tensors) {
  auto bytes = EncodeSafetensors(tensors, {{"format", "pt"}});
  if (!bytes.ok()) return bytes.status();
  meta.weights_size = bytes->size();
  meta.weights_sha256 = Sha256Hex(*bytes);
  if (absl::Status st = MakeDirs(dir); !st.ok()) return st;
  if (absl::Status st = WriteFileAtomic(JoinPath(dir, meta.weights_file), *bytes); !st.ok())
    return st;
  return v2t::WriteModelJson(JoinPath(dir, v2t::kModelJson), meta);
}

}  // namespace vicx::testing
