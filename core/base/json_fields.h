// Typed, range-checked reads of one JSON object's fields, for the files we parse (model.json,
// calibration.json): every error names the file and the dotted field path
// ("model.json: field 'architecture.hidden' = 0 is outside 2..16384"), and nothing throws.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"

namespace vicx {

class JsonFields {
 public:
  // `obj` must outlive this; `prefix` is the dotted path to it ("architecture.").
  JsonFields(const nlohmann::json& obj, std::string path, std::string prefix)
      : obj_(obj), path_(std::move(path)), prefix_(std::move(prefix)) {}

  bool Has(const std::string& field) const { return obj_.contains(field); }
  // DATA_LOSS: "PATH: field 'PREFIXFIELD' WHAT".
  absl::Status Bad(const std::string& field, const std::string& what) const;
  absl::StatusOr<const nlohmann::json*> Get(const std::string& field) const;
  absl::StatusOr<const nlohmann::json*> Object(const std::string& field) const;
  absl::StatusOr<std::string> String(const std::string& field) const;
  absl::StatusOr<int64_t> Int(const std::string& field, int64_t lo, int64_t hi) const;
  // Finite numbers only.
  absl::StatusOr<double> Number(const std::string& field) const;
  absl::StatusOr<std::vector<double>> Numbers(const std::string& field, size_t n) const;

 private:
  const nlohmann::json& obj_;
  std::string path_, prefix_;
};

// Parses `text` as a JSON object and hands it to `parse` (a function of the object and `path`
// returning an absl::StatusOr): DATA_LOSS naming `path` when it is not a JSON object, and should
// `parse` let a json exception escape (JsonFields checks types before every read, so it should
// not), that too, as DATA_LOSS rather than a crash.
template <typename Parse>
auto ParseJsonObject(absl::string_view text, const std::string& path, Parse parse)
    -> decltype(parse(nlohmann::json(), path)) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return absl::DataLossError(absl::StrCat("'", path, "' is not a valid JSON object"));
  }
  try {
    return parse(j, path);
  } catch (const nlohmann::json::exception& e) {
    return absl::DataLossError(absl::StrCat(path, ": malformed (", e.what(), ")"));
  }
}

}  // namespace vicx
