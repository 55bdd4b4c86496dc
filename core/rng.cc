#include "core/rng.h"

#include <cmath>

namespace vicx {

double Rng::Normal() {
  // 1 - Uniform() lies in (0, 1], so the log is finite.
  const double u1 = 1.0 - Uniform();
  const double u2 = Uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

uint64_t SeedFor(uint64_t seed, const char* salt) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a over the salt, then mixed with the seed.
  for (const char* p = salt; *p; ++p) {
    h ^= static_cast<unsigned char>(*p);
    h *= 1099511628211ull;
  }
  Rng mix(h ^ (seed * 0x9E3779B97F4A7C15ull));
  return mix.NextU64();
}

}  // namespace vicx
