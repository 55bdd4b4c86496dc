// Who is calling: bearer-token authentication of RPCs, and the client an RPC counts against.
//
// Callers send "authorization: Bearer TOKEN" metadata. The comparison takes the same time
// wherever the first differing byte is, so the token cannot be guessed byte by byte from
// response times; tokens are never logged. A server may hold one token per client; the
// per-client share of admission slots then counts by token, else by the caller's address.
#pragma once

#include <string>
#include <vector>

#include "absl/strings/string_view.h"

namespace vicx::server {

// Equal bytes, in time that depends only on the lengths.
bool ConstantTimeEquals(absl::string_view a, absl::string_view b);

// Whether an "authorization" metadata value carries `token` ("Bearer " prefix, case-insensitive
// scheme, as RFC 6750 allows).
bool BearerTokenMatches(absl::string_view authorization, absl::string_view token);

// The index of the token among `tokens` that an "authorization" value carries, or -1. Every
// token is compared, so the time does not tell which one matched either.
int MatchingToken(absl::string_view authorization, const std::vector<std::string>& tokens);

// A gRPC peer string without its port ("ipv4:10.0.0.7:53412" -> "ipv4:10.0.0.7",
// "ipv6:[::1]:53412" -> "ipv6:[::1]"): the client a connection comes from.
std::string PeerHost(absl::string_view peer);

}  // namespace vicx::server
