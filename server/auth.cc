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

int MatchingToken(absl::string_view authorization, const std::vector<std::string>& tokens) {
  int found = -1;
  for (size_t i = 0; i < tokens.size(); ++i) {
    if (BearerTokenMatches(authorization, tokens[i]) && found < 0) found = int(i);
  }
  return found;
}

std::string PeerHost(absl::string_view peer) {
  // The port follows the last colon; an IPv6 address is bracketed, so its colons come before.
  const size_t colon = peer.rfind(':');
  const size_t bracket = peer.rfind(']');
  if (colon == absl::string_view::npos || (bracket != absl::string_view::npos && colon < bracket) ||
      colon == peer.find(':')) {
    return std::string(peer);  // no port ("unix:/path")
  }
  return std::string(peer.substr(0, colon));
}

}  // namespace vicx::server
