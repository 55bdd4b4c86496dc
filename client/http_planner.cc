#include "client/http_planner.h"

#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <nlohmann/json.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/file_util.h"
#include "core/status_macros.h"
#include "core/video.h"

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

absl::StatusOr<std::string> Dechunk(absl::string_view body) {
  std::string out;
  while (true) {
    const size_t eol = body.find("\r\n");
    if (eol == absl::string_view::npos) return absl::DataLossError("chunked body: truncated");
    std::string size_text(absl::StripAsciiWhitespace(body.substr(0, eol)));
    size_text = size_text.substr(0, size_text.find(';'));
    uint64_t n = 0;
    if (!absl::SimpleHexAtoi(size_text, &n)) return absl::DataLossError("chunked body: bad size");
    body.remove_prefix(eol + 2);
    if (n == 0) return out;
    if (body.size() < n + 2) return absl::DataLossError("chunked body: truncated");
    out.append(body.data(), n);
    body.remove_prefix(n + 2);
  }
}

absl::StatusOr<Image> DecodeB64Png(const json& j, const std::string& field) {
  if (!j.is_object() || !j.contains("png_base64") || !j["png_base64"].is_string()) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": {\"png_base64\": ...} expected"));
  }
  std::string png;
  if (!absl::Base64Unescape(j["png_base64"].get<std::string>(), &png)) {
    return absl::InvalidArgumentError(absl::StrCat(field, ".png_base64: not base64"));
  }
  auto img = DecodePng(png);
  if (!img.ok())
    return absl::InvalidArgumentError(absl::StrCat(field, ": ", img.status().message()));
  if (img->channels != 3) return absl::InvalidArgumentError(absl::StrCat(field, ": RGB expected"));
  return img;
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
  const size_t head_end = raw.find("\r\n\r\n");
  if (head_end == std::string::npos) return absl::DataLossError("HTTP response: no header end");
  std::vector<std::string> lines = absl::StrSplit(raw.substr(0, head_end), "\r\n");
  std::vector<std::string> status_line = absl::StrSplit(lines[0], absl::MaxSplits(' ', 2));
  HttpResponse out;
  if (status_line.size() < 2 || status_line[0].rfind("HTTP/1.", 0) != 0 ||
      !absl::SimpleAtoi(status_line[1], &out.status)) {
    return absl::DataLossError(absl::StrCat("HTTP response: bad status line '", lines[0], "'"));
  }
  int64_t content_length = -1;
  bool chunked = false;
  for (size_t i = 1; i < lines.size(); ++i) {
    const size_t colon = lines[i].find(':');
    if (colon == std::string::npos) continue;
    const std::string name = absl::AsciiStrToLower(lines[i].substr(0, colon));
    const std::string value(absl::StripAsciiWhitespace(lines[i].substr(colon + 1)));
    if (name == "content-length" && !absl::SimpleAtoi(value, &content_length)) {
      return absl::DataLossError("HTTP response: bad Content-Length");
    }
    if (name == "transfer-encoding" &&
        absl::AsciiStrToLower(value).find("chunked") != std::string::npos) {
      chunked = true;
    }
  }
  absl::string_view body_view = absl::string_view(raw).substr(head_end + 4);
  if (chunked) {
    VICX_ASSIGN_OR_RETURN(out.body, Dechunk(body_view));
  } else if (content_length >= 0) {
    if (body_view.size() < size_t(content_length)) {
      return absl::DataLossError(absl::StrCat("HTTP response: body cut short (", body_view.size(),
                                              " of ", content_length, " bytes)"));
    }
    out.body = std::string(body_view.substr(0, size_t(content_length)));
  } else {
    out.body = std::string(body_view);
  }
  return out;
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
  json q = {{"prompt", r.prompt}, {"num_frames", r.num_frames},
            {"task", r.task},     {"embodiment", sim::EmbodimentName(r.embodiment)},
            {"seed", r.seed},     {"cycle", r.cycle}};
  if (!r.observation.empty()) {
    VICX_ASSIGN_OR_RETURN(std::string png, EncodePng(r.observation, 1));
    q["image"] = {{"png_base64", absl::Base64Escape(png)}};
  }
  const std::string where = absl::StrCat("planner ", o_.url);
  auto resp = HttpPost(host_, port_, path_, "application/json", q.dump(), o_.deadline,
                       o_.max_response_bytes);
  if (!resp.ok())
    return absl::Status(resp.status().code(), absl::StrCat(where, ": ", resp.status().message()));
  const json j = json::parse(resp->body, nullptr, false);
  if (resp->status != 200) {
    const std::string why =
        (!j.is_discarded() && j.is_object() && j.contains("error") && j["error"].is_string())
            ? j["error"].get<std::string>()
            : resp->body.substr(0, 200);
    return absl::UnavailableError(absl::StrCat(where, ": HTTP ", resp->status, ": ", why));
  }
  auto bad = [&](absl::string_view why) {
    return absl::DataLossError(absl::StrCat(where, " sent a bad response: ", why));
  };
  if (j.is_discarded() || !j.is_object()) return bad("not a JSON object");
  PlanVideo plan;
  const std::string kind = j.value("kind", "full_scene");
  if (kind != "full_scene" && kind != "arm_only") return bad("kind: not full_scene or arm_only");
  plan.arm_only = kind == "arm_only";
  if (j.contains("frames")) {
    if (!j["frames"].is_array()) return bad("frames: not an array");
    if (j["frames"].size() > 512) return bad("frames: more than 512");
    for (size_t i = 0; i < j["frames"].size(); ++i) {
      auto img = DecodeB64Png(j["frames"][i], absl::StrCat("frames[", i, "]"));
      if (!img.ok()) return bad(img.status().message());
      if (!plan.frames.empty() &&
          (img->width != plan.frames[0].width || img->height != plan.frames[0].height)) {
        return bad(absl::StrCat("frames[", i, "]: size differs from frames[0]"));
      }
      plan.frames.push_back(std::move(*img));
    }
  } else if (j.contains("mp4_base64") && j["mp4_base64"].is_string()) {
    std::string mp4;
    if (!absl::Base64Unescape(j["mp4_base64"].get<std::string>(), &mp4))
      return bad("mp4_base64: not base64");
    // OpenCV reads videos from files only.
    char tmpl[] = "/tmp/vicx-plan-XXXXXX.mp4";
    const int fd = ::mkstemps(tmpl, 4);
    if (fd < 0) return absl::UnavailableError("cannot create a temporary file for the plan video");
    absl::Status w = WriteAll(fd, mp4, tmpl);
    ::close(fd);
    auto frames = w.ok() ? ReadVideoFrames(tmpl, 512) : absl::StatusOr<std::vector<Image>>(w);
    ::unlink(tmpl);
    if (!frames.ok()) return bad(absl::StrCat("mp4_base64: ", frames.status().message()));
    plan.frames = std::move(*frames);
  } else {
    return bad("neither frames nor mp4_base64");
  }
  if (plan.frames.empty()) return bad("no frames");
  return plan;
}

}  // namespace vicx
