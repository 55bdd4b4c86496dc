#include "server/auth.h"

#include "absl/strings/match.h"

namespace vicx::server {

bool ConstantTimeEquals(absl::string_view a, absl::string_view b) {
  // Walk the longer of the two so that neither length cuts the loop short.
  const size_t n = a.size() > b.size() ? a.size() : b.size();
  volatile unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff = static_cast<unsigned char>(diff | (x ^ y));
  }
  return diff == 0;
}

bool BearerTokenMatches(absl::string_view authorization, absl::string_view token) {
  constexpr absl::string_view kScheme = "bearer ";
  if (token.empty() || authorization.size() < kScheme.size()) return false;
  if (!absl::EqualsIgnoreCase(authorization.substr(0, kScheme.size()), kScheme)) return false;
  return ConstantTimeEquals(authorization.substr(kScheme.size()), token);
}

}  // namespace vicx::server
