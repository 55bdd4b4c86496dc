// Bearer-token authentication of RPCs.
//
// Callers send "authorization: Bearer TOKEN" metadata. The comparison takes the same time
// wherever the first differing byte is, so the token cannot be guessed byte by byte from
// response times; tokens are never logged.
#pragma once

#include <string>

#include "absl/strings/string_view.h"

namespace vicx::server {

// Equal bytes, in time that depends only on the lengths.
bool ConstantTimeEquals(absl::string_view a, absl::string_view b);

// Whether an "authorization" metadata value carries `token` ("Bearer " prefix, case-insensitive
// scheme, as RFC 6750 allows).
bool BearerTokenMatches(absl::string_view authorization, absl::string_view token);

}  // namespace vicx::server
