#include "core/base/rng.h"

namespace vicx {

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
