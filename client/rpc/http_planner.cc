#include "client/rpc/http_planner.h"

#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <nlohmann/json.hpp>

#include "absl/strings/escaping.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"

namespace vicx {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

class Socket {
 public:
  explicit Socket(int fd) : fd_(fd) {}
  ~Socket() {
    if (fd_ >= 0) ::close(fd_);
  }
  int fd() const { return fd_; }

 private:
  int fd_;
};

int MsLeft(Clock::time_point until) {
  return int(std::max<int64_t>(
      0, std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count()));
}

absl::Status Unavailable(absl::string_view what) {
  return absl::UnavailableError(absl::StrCat(what, ": ", std::strerror(errno)));
}

}  // namespace

absl::StatusOr<HttpResponse> HttpPost(const std::string& host, const std::string& port,
                                      const std::string& path, const std::string& content_type,
                                      const std::string& body, std::chrono::milliseconds deadline,
                                      size_t max_bytes) {
  const auto until = Clock::now() + deadline;
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  if (int rc = ::getaddrinfo(host.c_str(), port.c_str(), &hints, &res); rc != 0) {
    return absl::UnavailableError(absl::StrCat(host, ":", port, ": ", gai_strerror(rc)));
  }
  int fd = -1;
  for (addrinfo* a = res; a != nullptr && fd < 0; a = a->ai_next) {
    fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
    if (fd >= 0 && ::connect(fd, a->ai_addr, a->ai_addrlen) != 0) {
      ::close(fd);
      fd = -1;
    }
  }
  ::freeaddrinfo(res);
  if (fd < 0) return Unavailable(absl::StrCat("connect to ", host, ":", port));
  Socket sock(fd);
  const std::string req =
      absl::StrCat("POST ", path, " HTTP/1.1\r\nHost: ", host, ":", port,
                   "\r\nContent-Type: ", content_type, "\r\nContent-Length: ", body.size(),
                   "\r\nAccept: application/json\r\nConnection: close\r\n\r\n", body);
  for (size_t sent = 0; sent < req.size();) {
    pollfd p{fd, POLLOUT, 0};
    if (::poll(&p, 1, MsLeft(until)) <= 0)
      return absl::DeadlineExceededError("HTTP send: deadline");
    const ssize_t n = ::send(fd, req.data() + sent, req.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno != EINTR) return Unavailable("HTTP send");
    if (n > 0) sent += size_t(n);
  }
  std::string raw;
  char buf[65536];
  while (true) {
    pollfd p{fd, POLLIN, 0};
    const int pr = ::poll(&p, 1, MsLeft(until));
    if (pr == 0) return absl::DeadlineExceededError("HTTP response: deadline exceeded");
    if (pr < 0 && errno != EINTR) return Unavailable("HTTP poll");
    const ssize_t n = ::recv(fd, buf, sizeof(buf), 0);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return Unavailable("HTTP recv");
    if (n == 0) break;
    raw.append(buf, size_t(n));
    if (raw.size() > max_bytes) {
      return absl::ResourceExhaustedError(
          absl::StrCat("HTTP response: larger than ", max_bytes, " bytes"));
    }
  }
  return ParseHttpResponse(raw);
}

absl::StatusOr<std::unique_ptr<HttpPlanner>> HttpPlanner::Create(const HttpPlannerOptions& o) {
  const std::string prefix = "http://";
  if (o.url.rfind(prefix, 0) != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("planner url: '", o.url, "' does not start with http://"));
  }
  std::string rest = o.url.substr(prefix.size());
  const size_t slash = rest.find('/');
  std::string hostport = rest.substr(0, slash);
  std::unique_ptr<HttpPlanner> p(new HttpPlanner());
  p->o_ = o;
  p->path_ = slash == std::string::npos ? "/" : rest.substr(slash);
  const size_t colon = hostport.rfind(':');
  p->host_ = colon == std::string::npos ? hostport : hostport.substr(0, colon);
  p->port_ = colon == std::string::npos ? "80" : hostport.substr(colon + 1);
  int port_num = 0;
  if (p->host_.empty() || !absl::SimpleAtoi(p->port_, &port_num) || port_num < 1 ||
      port_num > 65535) {
    return absl::InvalidArgumentError(
        absl::StrCat("planner url: '", o.url, "' has no valid host:port"));
  }
  return p;
}

absl::StatusOr<PlanVideo> HttpPlanner::Plan(const PlanRequest& r) {
  json q = {{"prompt", r.prompt},
            {"num_frames", r.num_frames},
            {"task", r.task},
            {"seed", r.seed},
            {"cycle", r.cycle}};
  if (r.embodiment) q["embodiment"] = sim::EmbodimentName(*r.embodiment);
  if (!r.observation.empty()) {
    VICX_ASSIGN_OR_RETURN(std::string png, EncodePng(r.observation, 1));
    q["image"] = {{"png_base64", absl::Base64Escape(png)}};
  }
  const std::string where = absl::StrCat("planner ", o_.url);
  auto resp = HttpPost(host_, port_, path_, "application/json",
                       q.dump(-1, ' ', false, json::error_handler_t::replace), o_.deadline,
                       o_.max_response_bytes);
  if (!resp.ok())
    return absl::Status(resp.status().code(), absl::StrCat(where, ": ", resp.status().message()));
  VICX_ASSIGN_OR_RETURN(HttpPlan wire, ParsePlanResponse(*resp, where));
  PlanVideo plan;
  plan.frames = std::move(wire.frames);
  plan.arm_only = wire.arm_only;
  return plan;
}

}  // namespace vicx
