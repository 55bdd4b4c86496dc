// The HTTP planner against a small server speaking the documented JSON form
// (docs/http-planner.md) on a loopback port.
#include "client/rpc/http_planner.h"

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include <nlohmann/json.hpp>

#include "absl/strings/escaping.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace vicx {
namespace {

using nlohmann::json;

// What the test server answers.
enum class Mode { kFrames, kChunked, kError, kGarbage, kShortBody };

// A one-thread HTTP/1.1 server: one request per connection, as the planner sends them.
class JsonPlannerServer {
 public:
  explicit JsonPlannerServer(Mode mode) : mode_(mode) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
    EXPECT_EQ(::listen(fd_, 4), 0);
    socklen_t len = sizeof(a);
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] { Serve(); });
  }
  ~JsonPlannerServer() {
    ::shutdown(fd_, SHUT_RDWR);
    ::close(fd_);
    thread_.join();
  }
  std::string url() const { return absl::StrCat("http://127.0.0.1:", port_, "/v1/generate"); }
  json last_request() const { return last_; }
  std::string last_path() const { return path_; }

 private:
  void Serve() {
    while (true) {
      const int c = ::accept(fd_, nullptr, nullptr);
      if (c < 0) return;
      std::string in;
      char buf[65536];
      size_t need = std::string::npos;
      while (need == std::string::npos || in.size() < need) {
        const ssize_t n = ::recv(c, buf, sizeof(buf), 0);
        if (n <= 0) break;
        in.append(buf, size_t(n));
        const size_t end = in.find("\r\n\r\n");
        if (need == std::string::npos && end != std::string::npos) {
          const size_t cl = in.find("Content-Length: ");
          size_t len = 0;
          if (cl != std::string::npos) {
            (void)absl::SimpleAtoi(in.substr(cl + 16, in.find("\r\n", cl) - cl - 16), &len);
          }
          need = end + 4 + len;
        }
      }
      path_ = in.substr(5, in.find(' ', 5) - 5);
      last_ = json::parse(in.substr(in.find("\r\n\r\n") + 4), nullptr, false);
      const std::string reply = Reply();
      (void)::send(c, reply.data(), reply.size(), MSG_NOSIGNAL);
      ::close(c);
    }
  }

  std::string Reply() {
    auto http = [](int code, const std::string& body) {
      return absl::StrCat("HTTP/1.1 ", code, code == 200 ? " OK" : " Service Unavailable",
                          "\r\nContent-Type: application/json\r\nContent-Length: ", body.size(),
                          "\r\n\r\n", body);
    };
    if (mode_ == Mode::kError) return http(503, R"({"error": "model overloaded"})");
    if (mode_ == Mode::kGarbage) return http(200, "this is not json");
    // The "video": the observation with a white square moving right, one step per frame.
    std::string png;
    EXPECT_TRUE(absl::Base64Unescape(last_["image"]["png_base64"].get<std::string>(), &png));
    Image img = *DecodePng(png);
    json frames = json::array();
    for (int i = 0; i < last_["num_frames"].get<int>(); ++i) {
      Image f = img;
      for (int y = 0; y < 4; ++y)
        for (int x = i; x < i + 4 && x < f.width; ++x)
          for (int ch = 0; ch < 3; ++ch) f.row(y)[3 * x + ch] = 255;
      frames.push_back({{"png_base64", absl::Base64Escape(*EncodePng(f))}});
    }
    const std::string body = json{{"frames", frames}}.dump();
    if (mode_ == Mode::kShortBody) return http(200, body).substr(0, 200);
    if (mode_ == Mode::kChunked) {
      std::string out = "HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\n";
      for (size_t at = 0; at < body.size(); at += 1000) {
        const std::string part = body.substr(at, 1000);
        absl::StrAppend(&out, absl::Hex(part.size()), "\r\n", part, "\r\n");
      }
      return out + "0\r\n\r\n";
    }
    return http(200, body);
  }

  Mode mode_;
  int fd_ = -1;
  int port_ = 0;
  std::thread thread_;
  json last_;
  std::string path_;
};

PlanRequest Request() {
  PlanRequest r;
  r.observation = Image(32, 24, 3);
  for (size_t i = 0; i < r.observation.pixels.size(); ++i)
    r.observation.pixels[i] = uint8_t(i % 251);
  r.prompt = "Goal: press the button.";
  r.num_frames = 6;
  r.task = "button-press";
  r.embodiment = sim::Embodiment::kIndustrial;
  r.seed = 100003;
  r.cycle = 2;
  return r;
}

TEST(HttpPlanner, SendsTheDocumentedFormAndReadsFrames) {
  for (Mode mode : {Mode::kFrames, Mode::kChunked}) {
    JsonPlannerServer server(mode);
    auto planner = HttpPlanner::Create({server.url()});
    ASSERT_TRUE(planner.ok()) << planner.status();
    const PlanRequest req = Request();
    auto plan = (*planner)->Plan(req);
    ASSERT_TRUE(plan.ok()) << plan.status();
    EXPECT_EQ(server.last_path(), "/v1/generate");
    const json q = server.last_request();
    EXPECT_EQ(q["prompt"], req.prompt);
    EXPECT_EQ(q["num_frames"], 6);
    EXPECT_EQ(q["task"], "button-press");
    EXPECT_EQ(q["embodiment"], "industrial");
    EXPECT_EQ(q["seed"], 100003);
    EXPECT_EQ(q["cycle"], 2);
    ASSERT_EQ(plan->frames.size(), 6u);
    EXPECT_FALSE(plan->arm_only);  // the default kind: a video model's full scene
    EXPECT_TRUE(plan->true_states.empty());
    // Frame i is the observation with the square at x = i: lossless both ways.
    Image want = req.observation;
    for (int y = 0; y < 4; ++y)
      for (int x = 5; x < 9; ++x)
        for (int ch = 0; ch < 3; ++ch) want.row(y)[3 * x + ch] = 255;
    EXPECT_EQ(plan->frames[5].pixels, want.pixels);
  }
}

TEST(HttpPlanner, ErrorsSayWhatTheEndpointDid) {
  {
    JsonPlannerServer server(Mode::kError);
    auto st = (*HttpPlanner::Create({server.url()}))->Plan(Request()).status();
    EXPECT_EQ(st.code(), absl::StatusCode::kUnavailable);
    EXPECT_NE(st.message().find("HTTP 503: model overloaded"), absl::string_view::npos) << st;
  }
  {
    JsonPlannerServer server(Mode::kGarbage);
    auto st = (*HttpPlanner::Create({server.url()}))->Plan(Request()).status();
    EXPECT_EQ(st.code(), absl::StatusCode::kDataLoss);
    EXPECT_NE(st.message().find("not a JSON object"), absl::string_view::npos) << st;
  }
  {
    JsonPlannerServer server(Mode::kShortBody);
    auto st = (*HttpPlanner::Create({server.url()}))->Plan(Request()).status();
    EXPECT_NE(st.message().find("cut short"), absl::string_view::npos) << st;
  }
  // Nobody listening, and bad URLs.
  HttpPlannerOptions o;
  o.url = "http://127.0.0.1:1/x";
  EXPECT_EQ((*HttpPlanner::Create(o))->Plan(Request()).status().code(),
            absl::StatusCode::kUnavailable);
  for (const char* bad : {"https://h:1/", "http://", "http://host:notaport/", "http://h:70000/"}) {
    o.url = bad;
    EXPECT_EQ(HttpPlanner::Create(o).status().code(), absl::StatusCode::kInvalidArgument) << bad;
  }
}

}  // namespace
}  // namespace vicx
