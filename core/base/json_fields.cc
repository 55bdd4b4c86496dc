#include "core/base/json_fields.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace vicx {

using nlohmann::json;

absl::Status JsonFields::Bad(const std::string& field, const std::string& what) const {
  return absl::DataLossError(absl::StrCat(path_, ": field '", prefix_, field, "' ", what));
}

absl::StatusOr<const json*> JsonFields::Get(const std::string& field) const {
  const auto it = obj_.find(field);
  if (it == obj_.end()) return Bad(field, "is missing");
  return &*it;
}

absl::StatusOr<const json*> JsonFields::Object(const std::string& field) const {
  VICX_ASSIGN_OR_RETURN(const json* v, Get(field));
  if (!v->is_object()) return Bad(field, "is not an object");
  return v;
}

absl::StatusOr<std::string> JsonFields::String(const std::string& field) const {
  VICX_ASSIGN_OR_RETURN(const json* v, Get(field));
  if (!v->is_string()) return Bad(field, "is not a string");
  return v->get<std::string>();
}

absl::StatusOr<int64_t> JsonFields::Int(const std::string& field, int64_t lo, int64_t hi) const {
  VICX_ASSIGN_OR_RETURN(const json* v, Get(field));
  if (!v->is_number_integer()) return Bad(field, "is not an integer");
  // Unsigned values above INT64_MAX would wrap in get<int64_t>.
  if (v->is_number_unsigned() && v->get<uint64_t>() > uint64_t(hi)) {
    return Bad(field, absl::StrCat("= ", v->get<uint64_t>(), " is outside ", lo, "..", hi));
  }
  const int64_t x = v->get<int64_t>();
  if (x < lo || x > hi) return Bad(field, absl::StrCat("= ", x, " is outside ", lo, "..", hi));
  return x;
}

absl::StatusOr<double> JsonFields::Number(const std::string& field) const {
  VICX_ASSIGN_OR_RETURN(const json* v, Get(field));
  if (!v->is_number()) return Bad(field, "is not a number");
  const double x = v->get<double>();
  if (!std::isfinite(x)) return Bad(field, "is not finite");
  return x;
}

absl::StatusOr<std::vector<double>> JsonFields::Numbers(const std::string& field, size_t n) const {
  VICX_ASSIGN_OR_RETURN(const json* v, Get(field));
  if (!v->is_array() || v->size() != n) return Bad(field, absl::StrCat("is not a list of ", n));
  std::vector<double> out;
  for (const json& e : *v) {
    if (!e.is_number()) return Bad(field, "holds a non-number");
    out.push_back(e.get<double>());
    if (!std::isfinite(out.back())) return Bad(field, "holds a non-finite number");
  }
  return out;
}

}  // namespace vicx
