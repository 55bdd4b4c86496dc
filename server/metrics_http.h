// A minimal HTTP/1.x server for Prometheus scrapes: GET /metrics -> text exposition format.
//
// Written here rather than taken from prometheus-cpp's civetweb-based Exposer, whose master
// thread aborted with "stack smashing detected" on the first connection inside our test binary
// (Debian's civetweb 1.15; root cause not found). A scrape endpoint needs little: one thread,
// one request per connection, bounded request size and time, and a clean stop.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "absl/status/statusor.h"

namespace vicx::server {

class MetricsHttpServer {
 public:
  // Listens on `listen` ("host:port", IPv4 or a name resolving to it; port 0 picks a free one)
  // and answers GET /metrics with `render()`.
  static absl::StatusOr<std::unique_ptr<MetricsHttpServer>> Start(
      const std::string& listen, std::function<std::string()> render);
  ~MetricsHttpServer();  // stops accepting and joins the thread

  int port() const { return port_; }

 private:
  MetricsHttpServer() = default;
  void Loop();
  void Serve(int fd);

  int listen_fd_ = -1;
  int port_ = 0;
  std::function<std::string()> render_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace vicx::server
