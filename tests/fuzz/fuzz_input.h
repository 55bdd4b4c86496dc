// What every fuzz target shares: the libFuzzer entry point's signature and the split of one
// input into the files a loader reads together (model.json + weights, manifest + shard).
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>

#include "absl/strings/string_view.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace vicx::fuzz {

inline absl::string_view Bytes(const uint8_t* data, size_t size) {
  return absl::string_view(reinterpret_cast<const char*>(data), size);
}

// "first\0second": JSON text cannot hold a raw NUL, so the first NUL ends the JSON part.
inline std::pair<absl::string_view, absl::string_view> SplitAtNul(absl::string_view in) {
  const size_t nul = in.find('\0');
  if (nul == absl::string_view::npos) return {in, absl::string_view()};
  return {in.substr(0, nul), in.substr(nul + 1)};
}

}  // namespace vicx::fuzz
