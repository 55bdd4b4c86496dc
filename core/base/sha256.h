// SHA-256 digests for integrity checks of datasets, stores and model files.
//
// Manifests record the SHA-256 of every file they name so that a Python user can verify them
// with hashlib alone, and so that a truncated or edited file is refused at load time.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include "absl/strings/string_view.h"

#include "absl/status/statusor.h"

namespace vicx {

class Sha256 {
 public:
  Sha256();
  void Update(const void* data, size_t size);
  void Update(absl::string_view s) { Update(s.data(), s.size()); }
  // Lower-case hex digest; the object must not be updated afterwards.
  std::string HexDigest();

 private:
  void Block(const uint8_t* p);
  uint32_t h_[8];
  uint8_t buf_[64];
  size_t buf_len_ = 0;
  uint64_t total_ = 0;
};

std::string Sha256Hex(absl::string_view data);
absl::StatusOr<std::string> Sha256File(const std::string& path);
// Exactly `digits` lower-case hex digits: a sha256 as Sha256Hex writes it (64), or an id cut
// from one (16).
bool IsLowerHex(absl::string_view s, size_t digits);

}  // namespace vicx
