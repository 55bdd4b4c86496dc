// Reading and writing tensors in the standard safetensors format (F32 only).
//
// V2T-ICON's weights travel between the LibTorch trainer, the Eigen engine and Python users as
// one `model.safetensors` file, so the format is the stock one that `safetensors.torch` reads:
// an 8-byte little-endian header length N, N bytes of JSON header (padded with spaces to a
// multiple of 8) mapping each tensor name to its dtype, shape and byte range in the data block,
// an optional "__metadata__" string map, then the data block itself. Readers here treat the file
// as untrusted: every length is bounded before anything is allocated, the tensors must tile the
// data block exactly, and errors name the file and the tensor at fault.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace vicx {

struct NamedTensor {
  std::string name;
  std::vector<int64_t> shape;
  std::vector<float> data;  // row-major, product(shape) values
};

// Headers beyond this are refused unread (the format's reference reader uses the same cap).
inline constexpr uint64_t kMaxSafetensorsHeader = 100'000'000;

// Writes `tensors` (laid out in name order) and `metadata` to `path` atomically. Names must be
// unique, non-empty and not "__metadata__"; each tensor's data must match its shape.
absl::Status WriteSafetensors(const std::string& path, const std::vector<NamedTensor>& tensors,
                              const std::map<std::string, std::string>& metadata);

// The file's bytes as WriteSafetensors writes them (for callers that hash before writing).
absl::StatusOr<std::string> EncodeSafetensors(const std::vector<NamedTensor>& tensors,
                                              const std::map<std::string, std::string>& metadata);

// Reads every tensor, returned in name order. Only F32 is accepted.
absl::StatusOr<std::vector<NamedTensor>> ReadSafetensors(const std::string& path);

// Same, from the file's bytes already in memory; `source` names them in errors.
absl::StatusOr<std::vector<NamedTensor>> DecodeSafetensors(absl::string_view bytes,
                                                           const std::string& source);

// The "__metadata__" map (empty if absent), reading only the header; the header is validated
// against the file's size as ReadSafetensors does.
absl::StatusOr<std::map<std::string, std::string>> ReadSafetensorsMetadata(const std::string& path);

// A weights file's tensors by name, for a loader that knows its network's exact tensors: each is
// taken once with its shape checked, and what is left over is an error, so a missing,
// misshapen, non-finite or unexpected tensor is refused with its name. `kind` says what the file
// should be ("pose-cnn") in the message for a missing tensor.
class TensorTable {
 public:
  TensorTable(const std::vector<NamedTensor>& tensors, std::string source, std::string kind);
  absl::StatusOr<const NamedTensor*> Take(const std::string& name,
                                          const std::vector<int64_t>& shape);
  // OK when every tensor was taken; else the error lists the others.
  absl::Status CheckAllTaken() const;

 private:
  std::map<std::string, const NamedTensor*> left_;
  std::string source_, kind_;
};

}  // namespace vicx
