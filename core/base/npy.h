// NumPy .npy files (format version 1.0, little-endian, C order).
//
// States and other numeric arrays are stored as .npy so a Python user reads them with
// numpy.load alone. Only the dtypes VICX writes are supported: float32 ('<f4'), float64
// ('<f8'), int32 ('<i4'), int64 ('<i8') and uint8 ('|u1').
#pragma once

#include <cstdint>
#include <string>
#include <vector>
#include "absl/strings/string_view.h"

#include "absl/status/statusor.h"

namespace vicx {

struct NpyArray {
  std::string dtype;             // numpy descr, e.g. "<f4"
  std::vector<int64_t> shape;    // C order
  std::string data;              // raw little-endian bytes
  int64_t num_elements() const;  // -1 if the product of the shape overflows
  size_t item_size() const;
};

std::string NpyEncode(const NpyArray& a);
absl::StatusOr<NpyArray> NpyDecode(absl::string_view bytes);

NpyArray NpyFromFloats(const std::vector<float>& v, std::vector<int64_t> shape);
// Copies the array into floats; fails unless dtype is "<f4".
absl::StatusOr<std::vector<float>> NpyToFloats(const NpyArray& a);

}  // namespace vicx
