// A video planner behind a JSON-over-HTTP endpoint (http://HOST:PORT/PATH), so a real video
// model (Wan, Veo, an in-house one) can be wrapped in a few lines of any web framework.
//
// The form (docs/http-planner.md has it in full):
//   POST PATH, Content-Type: application/json
//     {"prompt": str, "num_frames": int, "image": {"png_base64": str},
//      "task": str, "embodiment": str, "seed": int, "cycle": int}
//   200, application/json, either
//     {"frames": [{"png_base64": str}, ...], "kind": "full_scene" | "arm_only"}
//   or
//     {"mp4_base64": str, "kind": ...}
//   any other status: {"error": str} (or any body; it is quoted in the error).
// "kind" defaults to "full_scene" (what a video model makes): such frames are segmented before
// translation. Plain HTTP/1.1 over one connection per request; bodies sized by Content-Length
// or chunked; every call has a deadline.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "client/rpc/http_wire.h"
#include "client/rpc/video_planner.h"

namespace vicx {

struct HttpPlannerOptions {
  std::string url;  // http://HOST:PORT/PATH (no TLS here: put a local proxy in front)
  std::chrono::milliseconds deadline{120000};
  size_t max_response_bytes = size_t(512) << 20;
};

class HttpPlanner : public VideoPlanner {
 public:
  static absl::StatusOr<std::unique_ptr<HttpPlanner>> Create(const HttpPlannerOptions& options);
  absl::StatusOr<PlanVideo> Plan(const PlanRequest& request) override;

 private:
  HttpPlanner() = default;
  HttpPlannerOptions o_;
  std::string host_, port_, path_;
};

// One HTTP/1.1 POST; returns the status code and body. Exposed for tests.
absl::StatusOr<HttpResponse> HttpPost(const std::string& host, const std::string& port,
                                      const std::string& path, const std::string& content_type,
                                      const std::string& body, std::chrono::milliseconds deadline,
                                      size_t max_response_bytes);

}  // namespace vicx
