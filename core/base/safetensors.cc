#include "core/base/safetensors.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <utility>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/base/file_util.h"
#include "core/base/status_macros.h"

namespace vicx {
namespace {

// The data block is copied straight into floats; a big-endian host would need byte swaps.
static_assert(std::endian::native == std::endian::little, "safetensors I/O assumes little-endian");

using nlohmann::json;

constexpr char kMetadataKey[] = "__metadata__";

struct TensorEntry {
  std::string name;
  std::vector<int64_t> shape;
  uint64_t begin = 0, end = 0;  // relative to the data block
};

struct Header {
  std::vector<TensorEntry> tensors;  // in name order
  std::map<std::string, std::string> metadata;
};

std::string ShapeString(const std::vector<int64_t>& shape) {
  return absl::StrCat("[", absl::StrJoin(shape, ", "), "]");
}

uint64_t ReadLe64(const char* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= uint64_t(static_cast<unsigned char>(p[i])) << (8 * i);
  return v;
}

// Checks the header length field against the file size before anything is read or allocated.
absl::Status CheckHeaderLength(uint64_t n, uint64_t file_size, const std::string& source) {
  if (n > kMaxSafetensorsHeader) {
    return absl::DataLossError(absl::StrCat("safetensors '", source, "': header length ", n,
                                            " exceeds the ", kMaxSafetensorsHeader, "-byte cap"));
  }
  if (n > file_size - 8) {
    return absl::DataLossError(absl::StrCat("safetensors '", source, "': header length ", n,
                                            " runs past the end of the ", file_size,
                                            "-byte file (truncated?)"));
  }
  return absl::OkStatus();
}

// Parses and validates the JSON header against a data block of `data_size` bytes.
absl::StatusOr<Header> ParseHeader(absl::string_view text, uint64_t data_size,
                                   const std::string& source) {
  const std::string where = absl::StrCat("safetensors '", source, "'");
  auto bad = [&](const std::string& what) {
    return absl::DataLossError(absl::StrCat(where, ": ", what));
  };
  const json j = json::parse(text.begin(), text.end(), nullptr, false);
  if (j.is_discarded() || !j.is_object()) return bad("header is not a valid JSON object");
  Header h;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& name = it.key();
    const json& v = it.value();
    if (name == kMetadataKey) {
      if (!v.is_object()) return bad("'__metadata__' is not an object");
      for (auto m = v.begin(); m != v.end(); ++m) {
        if (!m.value().is_string()) {
          return bad(absl::StrCat("'__metadata__' value of '", m.key(), "' is not a string"));
        }
        h.metadata[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    const std::string tw = absl::StrCat("tensor '", name, "'");
    if (!v.is_object()) return bad(tw + " is not an object");
    const auto dtype = v.find("dtype");
    if (dtype == v.end() || !dtype->is_string()) return bad(tw + " has no string 'dtype'");
    if (dtype->get<std::string>() != "F32") {
      return bad(
          absl::StrCat(tw, " has dtype '", dtype->get<std::string>(), "'; only F32 is supported"));
    }
    const auto shape = v.find("shape");
    if (shape == v.end() || !shape->is_array()) return bad(tw + " has no 'shape' list");
    TensorEntry e;
    e.name = name;
    uint64_t count = 1;
    for (const json& d : *shape) {
      if (!d.is_number_unsigned())
        return bad(tw + ": 'shape' has an entry that is not a non-negative integer");
      const uint64_t dim = d.get<uint64_t>();
      if (dim > uint64_t(INT64_MAX) || __builtin_mul_overflow(count, dim, &count)) {
        return bad(tw + ": 'shape' overflows");
      }
      e.shape.push_back(int64_t(dim));
    }
    const auto offs = v.find("data_offsets");
    if (offs == v.end() || !offs->is_array() || offs->size() != 2 ||
        !(*offs)[0].is_number_unsigned() || !(*offs)[1].is_number_unsigned()) {
      return bad(tw + " needs 'data_offsets' [begin, end] of non-negative integers");
    }
    e.begin = (*offs)[0].get<uint64_t>();
    e.end = (*offs)[1].get<uint64_t>();
    if (e.begin > e.end || e.end > data_size) {
      return bad(absl::StrCat(tw, ": data_offsets [", e.begin, ", ", e.end, "] are outside the ",
                              data_size, "-byte data block"));
    }
    uint64_t bytes = 0;
    if (__builtin_mul_overflow(count, uint64_t{4}, &bytes) || bytes != e.end - e.begin) {
      return bad(absl::StrCat(tw, ": shape ", ShapeString(e.shape), " needs ", count,
                              " floats but data_offsets span ", e.end - e.begin, " bytes"));
    }
    h.tensors.push_back(std::move(e));
  }
  // The tensors must tile the data block: no overlap, no gap, nothing left over.
  std::vector<const TensorEntry*> by_offset;
  for (const TensorEntry& e : h.tensors) by_offset.push_back(&e);
  std::sort(by_offset.begin(), by_offset.end(), [](const TensorEntry* a, const TensorEntry* b) {
    return std::pair(a->begin, a->end) < std::pair(b->begin, b->end);
  });
  uint64_t pos = 0;
  const TensorEntry* prev = nullptr;
  for (const TensorEntry* e : by_offset) {
    if (e->begin < pos) {
      return bad(absl::StrCat("tensor '", e->name, "' overlaps tensor '", prev->name, "' (bytes ",
                              e->begin, "..", pos, ")"));
    }
    if (e->begin > pos) {
      return bad(absl::StrCat("gap of ", e->begin - pos, " bytes before tensor '", e->name, "'"));
    }
    pos = e->end;
    prev = e;
  }
  if (pos != data_size) {
    return bad(
        absl::StrCat("tensors cover ", pos, " bytes of the ", data_size, "-byte data block"));
  }
  // json's object iteration is already in key order, so h.tensors is in name order.
  return h;
}

}  // namespace

absl::StatusOr<std::string> EncodeSafetensors(const std::vector<NamedTensor>& tensors,
                                              const std::map<std::string, std::string>& metadata) {
  std::vector<const NamedTensor*> sorted;
  for (const NamedTensor& t : tensors) sorted.push_back(&t);
  std::sort(sorted.begin(), sorted.end(),
            [](const NamedTensor* a, const NamedTensor* b) { return a->name < b->name; });
  nlohmann::ordered_json header = nlohmann::ordered_json::object();
  if (!metadata.empty()) {
    nlohmann::ordered_json m = nlohmann::ordered_json::object();
    for (const auto& [k, v] : metadata) m[k] = v;
    header[kMetadataKey] = std::move(m);
  }
  uint64_t offset = 0;
  for (size_t i = 0; i < sorted.size(); ++i) {
    const NamedTensor& t = *sorted[i];
    if (t.name.empty() || t.name == kMetadataKey) {
      return absl::InvalidArgumentError(
          absl::StrCat("safetensors: invalid tensor name '", t.name, "'"));
    }
    if (i > 0 && sorted[i - 1]->name == t.name) {
      return absl::InvalidArgumentError(
          absl::StrCat("safetensors: tensor '", t.name, "' appears twice"));
    }
    uint64_t count = 1;
    for (int64_t d : t.shape) {
      if (d < 0 || __builtin_mul_overflow(count, uint64_t(d), &count)) {
        return absl::InvalidArgumentError(absl::StrCat(
            "safetensors: tensor '", t.name, "' has invalid shape ", ShapeString(t.shape)));
      }
    }
    if (count != t.data.size()) {
      return absl::InvalidArgumentError(absl::StrCat("safetensors: tensor '", t.name, "' shape ",
                                                     ShapeString(t.shape), " needs ", count,
                                                     " values but has ", t.data.size()));
    }
    const uint64_t bytes = count * 4;
    header[t.name] = {
        {"dtype", "F32"}, {"shape", t.shape}, {"data_offsets", {offset, offset + bytes}}};
    offset += bytes;
  }
  std::string text = header.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
  text.append((8 - text.size() % 8) % 8, ' ');  // keeps the data block 8-byte aligned
  std::string out;
  out.reserve(8 + text.size() + offset);
  for (int i = 0; i < 8; ++i)
    out.push_back(static_cast<char>((uint64_t(text.size()) >> (8 * i)) & 0xFF));
  out += text;
  for (const NamedTensor* t : sorted) {
    out.append(reinterpret_cast<const char*>(t->data.data()), t->data.size() * sizeof(float));
  }
  return out;
}

absl::Status WriteSafetensors(const std::string& path, const std::vector<NamedTensor>& tensors,
                              const std::map<std::string, std::string>& metadata) {
  absl::StatusOr<std::string> bytes = EncodeSafetensors(tensors, metadata);
  if (!bytes.ok()) {
    return absl::Status(bytes.status().code(),
                        absl::StrCat("writing '", path, "': ", bytes.status().message()));
  }
  return WriteFileAtomic(path, *bytes);
}

absl::StatusOr<std::vector<NamedTensor>> DecodeSafetensors(absl::string_view bytes,
                                                           const std::string& source) {
  if (bytes.size() < 8) {
    return absl::DataLossError(absl::StrCat("safetensors '", source, "': file is ", bytes.size(),
                                            " bytes, shorter than the 8-byte header length"));
  }
  const uint64_t n = ReadLe64(bytes.data());
  VICX_RETURN_IF_ERROR(CheckHeaderLength(n, bytes.size(), source));
  const absl::string_view data = bytes.substr(8 + n);
  VICX_ASSIGN_OR_RETURN(Header h, ParseHeader(bytes.substr(8, n), data.size(), source));
  std::vector<NamedTensor> out;
  out.reserve(h.tensors.size());
  for (TensorEntry& e : h.tensors) {
    NamedTensor t;
    t.name = std::move(e.name);
    t.shape = std::move(e.shape);
    t.data.resize(static_cast<size_t>((e.end - e.begin) / 4));
    if (!t.data.empty()) std::memcpy(t.data.data(), data.data() + e.begin, e.end - e.begin);
    out.push_back(std::move(t));
  }
  return out;
}

absl::StatusOr<std::vector<NamedTensor>> ReadSafetensors(const std::string& path) {
  VICX_ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
  return DecodeSafetensors(bytes, path);
}

absl::StatusOr<std::map<std::string, std::string>> ReadSafetensorsMetadata(
    const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open safetensors '", path, "'"));
  const std::streamoff size = in.tellg();
  if (size < 8) {
    return absl::DataLossError(absl::StrCat("safetensors '", path, "': file is ", int64_t(size),
                                            " bytes, shorter than the 8-byte header length"));
  }
  char len[8];
  in.seekg(0);
  if (!in.read(len, 8)) {
    return absl::DataLossError(absl::StrCat("safetensors '", path, "': cannot read header"));
  }
  const uint64_t n = ReadLe64(len);
  VICX_RETURN_IF_ERROR(CheckHeaderLength(n, uint64_t(size), path));
  std::string text(static_cast<size_t>(n), '\0');
  if (!in.read(text.data(), std::streamsize(n))) {
    return absl::DataLossError(absl::StrCat("safetensors '", path, "': cannot read header"));
  }
  VICX_ASSIGN_OR_RETURN(Header h, ParseHeader(text, uint64_t(size) - 8 - n, path));
  return std::move(h.metadata);
}

TensorTable::TensorTable(const std::vector<NamedTensor>& tensors, std::string source,
                         std::string kind)
    : source_(std::move(source)), kind_(std::move(kind)) {
  for (const NamedTensor& t : tensors) left_[t.name] = &t;
}

absl::StatusOr<const NamedTensor*> TensorTable::Take(const std::string& name,
                                                     const std::vector<int64_t>& shape) {
  auto it = left_.find(name);
  if (it == left_.end()) {
    return absl::InvalidArgumentError(absl::StrCat(
        source_, ": tensor '", name, "' is missing (not a ", kind_, " weights file?)"));
  }
  const NamedTensor* t = it->second;
  if (t->shape != shape) {
    return absl::InvalidArgumentError(absl::StrCat(source_, ": tensor '", name, "' has shape [",
                                                   absl::StrJoin(t->shape, ", "), "], expected [",
                                                   absl::StrJoin(shape, ", "), "]"));
  }
  for (float v : t->data) {
    if (!std::isfinite(v))
      return absl::InvalidArgumentError(
          absl::StrCat(source_, ": tensor '", name, "' is not finite"));
  }
  left_.erase(it);
  return t;
}

absl::Status TensorTable::CheckAllTaken() const {
  if (left_.empty()) return absl::OkStatus();
  std::vector<std::string> extra;
  for (const auto& [name, t] : left_) extra.push_back(name);
  return absl::InvalidArgumentError(
      absl::StrCat(source_, ": unexpected tensors ", absl::StrJoin(extra, ", ")));
}

}  // namespace vicx
