#include "core/base/npy.h"

#include <cstring>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace vicx {
namespace {

size_t ItemSize(absl::string_view dtype) {
  if (dtype == "<f4" || dtype == "<i4") return 4;
  if (dtype == "<f8" || dtype == "<i8") return 8;
  if (dtype == "|u1") return 1;
  return 0;
}

// Finds the value text of `'key':` in the header dict.
absl::StatusOr<absl::string_view> HeaderValue(absl::string_view header, absl::string_view key) {
  const std::string pat = absl::StrCat("'", key, "':");
  const size_t pos = header.find(pat);
  if (pos == absl::string_view::npos) {
    return absl::InvalidArgumentError(absl::StrCat("npy header lacks '", key, "'"));
  }
  absl::string_view rest = absl::StripLeadingAsciiWhitespace(header.substr(pos + pat.size()));
  return rest;
}

}  // namespace

int64_t NpyArray::num_elements() const {
  int64_t n = 1;
  for (int64_t d : shape) {
    if (__builtin_mul_overflow(n, d, &n)) return -1;
  }
  return n;
}

size_t NpyArray::item_size() const { return ItemSize(dtype); }

std::string NpyEncode(const NpyArray& a) {
  std::vector<std::string> dims;
  for (int64_t d : a.shape) dims.push_back(absl::StrCat(d));
  std::string shape = absl::StrJoin(dims, ", ");
  if (a.shape.size() == 1) shape += ",";
  std::string header =
      absl::StrCat("{'descr': '", a.dtype, "', 'fortran_order': False, 'shape': (", shape, "), }");
  // Pad so that magic(6) + version(2) + len(2) + header + '\n' is a multiple of 64.
  const size_t unpadded = 10 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header.push_back('\n');
  std::string out("\x93NUMPY\x01\x00", 8);
  out.push_back(static_cast<char>(header.size() & 0xFF));
  out.push_back(static_cast<char>((header.size() >> 8) & 0xFF));
  out += header;
  out += a.data;
  return out;
}

absl::StatusOr<NpyArray> NpyDecode(absl::string_view bytes) {
  if (bytes.size() < 10 || bytes.substr(0, 6) != absl::string_view("\x93NUMPY", 6)) {
    return absl::InvalidArgumentError("not an .npy file (bad magic)");
  }
  const int major = static_cast<unsigned char>(bytes[6]);
  size_t header_len, header_start;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) return absl::InvalidArgumentError("truncated .npy header");
    header_len = 0;
    for (int i = 0; i < 4; ++i)
      header_len |= size_t(static_cast<unsigned char>(bytes[8 + i])) << (8 * i);
    header_start = 12;
  } else {
    return absl::InvalidArgumentError(absl::StrCat("unsupported .npy version ", major));
  }
  if (bytes.size() < header_start + header_len)
    return absl::InvalidArgumentError("truncated .npy header");
  const absl::string_view header = bytes.substr(header_start, header_len);
  NpyArray a;
  auto descr = HeaderValue(header, "descr");
  if (!descr.ok()) return descr.status();
  absl::string_view d = *descr;
  if (d.size() < 2 || d[0] != '\'') return absl::InvalidArgumentError("bad npy descr");
  const size_t end = d.find('\'', 1);
  if (end == absl::string_view::npos) return absl::InvalidArgumentError("bad npy descr");
  a.dtype = std::string(d.substr(1, end - 1));
  if (a.dtype == "<u1" || a.dtype == "u1") a.dtype = "|u1";
  if (ItemSize(a.dtype) == 0)
    return absl::InvalidArgumentError(absl::StrCat("unsupported npy dtype '", a.dtype, "'"));
  auto fo = HeaderValue(header, "fortran_order");
  if (!fo.ok()) return fo.status();
  if (!absl::StartsWith(*fo, "False"))
    return absl::InvalidArgumentError("fortran-order .npy not supported");
  auto sh = HeaderValue(header, "shape");
  if (!sh.ok()) return sh.status();
  absl::string_view s = *sh;
  if (s.empty() || s[0] != '(') return absl::InvalidArgumentError("bad npy shape");
  const size_t close = s.find(')');
  if (close == absl::string_view::npos) return absl::InvalidArgumentError("bad npy shape");
  for (absl::string_view part :
       absl::StrSplit(s.substr(1, close - 1), ',', absl::SkipWhitespace())) {
    int64_t dim;
    if (!absl::SimpleAtoi(absl::StripAsciiWhitespace(part), &dim) || dim < 0 ||
        dim > (int64_t{1} << 40)) {
      return absl::InvalidArgumentError("bad npy shape dimension");
    }
    a.shape.push_back(dim);
  }
  const int64_t elements = a.num_elements();
  // Bounded so that the byte count cannot wrap around to match a short file.
  if (elements < 0 || elements > (int64_t{1} << 40) / int64_t(a.item_size())) {
    return absl::InvalidArgumentError("npy shape is too large");
  }
  const size_t want = size_t(elements) * a.item_size();
  const size_t data_start = header_start + header_len;
  if (bytes.size() - data_start != want) {
    return absl::InvalidArgumentError(
        absl::StrCat(".npy data is ", bytes.size() - data_start, " bytes, shape needs ", want));
  }
  a.data = std::string(bytes.substr(data_start));
  return a;
}

NpyArray NpyFromFloats(const std::vector<float>& v, std::vector<int64_t> shape) {
  NpyArray a;
  a.dtype = "<f4";
  a.shape = std::move(shape);
  a.data.assign(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float));
  return a;
}

absl::StatusOr<std::vector<float>> NpyToFloats(const NpyArray& a) {
  if (a.dtype != "<f4")
    return absl::InvalidArgumentError(absl::StrCat("expected float32 array, got '", a.dtype, "'"));
  const int64_t n = a.num_elements();
  if (n < 0 || a.data.size() != size_t(n) * sizeof(float)) {
    return absl::InvalidArgumentError("npy data size does not match its shape");
  }
  std::vector<float> v(static_cast<size_t>(n));
  std::memcpy(v.data(), a.data.data(), v.size() * sizeof(float));
  return v;
}

}  // namespace vicx
