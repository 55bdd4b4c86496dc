// The HTTP planner's wire format, parsed from bytes: the HTTP/1.1 response framing and the
// JSON plan in its body (the form is in client/rpc/http_planner.h and docs/http-planner.md).
//
// Kept apart from the socket code so that every byte an outside endpoint can send goes through
// two pure functions that the fuzzers (tests/fuzz/) call directly. Both return errors, never
// throw, on any input.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/image/image.h"

namespace vicx {

struct HttpResponse {
  int status = 0;
  std::string body;
};

// A whole response as read until the peer closed: status line, headers, then a body sized by
// Content-Length, chunked, or running to the end. DATA_LOSS on malformed or cut-short input.
absl::StatusOr<HttpResponse> ParseHttpResponse(absl::string_view raw);

// What a planner's 200 response holds (the HTTP planner turns it into a PlanVideo).
struct HttpPlan {
  std::vector<Image> frames;
  bool arm_only = false;
};

// The plan in a response. A status other than 200 is UNAVAILABLE quoting the endpoint's
// "error" (or the body's start); a malformed 200 body is DATA_LOSS naming the field. `where`
// starts every message ("planner http://...").
absl::StatusOr<HttpPlan> ParsePlanResponse(const HttpResponse& response, absl::string_view where);

}  // namespace vicx
