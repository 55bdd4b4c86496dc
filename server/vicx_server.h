// vicx-server as a library: the gRPC server, its health and reflection services, /metrics,
// the window batcher, loading and hot reload of the serving bundle, and draining shutdown.
//
// The binary (server_main.cc) adds flags and signals; integration tests start this class on an
// ephemeral loopback port. Health is NOT_SERVING until the model and store are loaded and
// verified, SERVING after, and NOT_SERVING again once draining begins.
#pragma once

#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <grpcpp/grpcpp.h>

#include "absl/status/statusor.h"
#include "server/metrics.h"
#include "server/translator_service.h"
#include "server/window_batcher.h"

namespace vicx::server {

struct ServerOptions {
  BundlePaths bundle;                             // model, store, optional ANN index
  std::string listen = "127.0.0.1:50051";         // host:port; port 0 picks a free one
  std::string metrics_listen = "127.0.0.1:9464";  // empty: metrics not served
  std::string tls_cert_file, tls_key_file;        // both or neither (PEM)
  int max_message_bytes = 64 << 20;
  ServiceOptions service;
  BatcherOptions batcher;
};

class VicxServer {
 public:
  // Listens, then loads the model and store on a background thread (health NOT_SERVING until
  // done). Fails at once on bad options or ports it cannot bind.
  static absl::StatusOr<std::unique_ptr<VicxServer>> Start(ServerOptions options);
  ~VicxServer();  // Shutdown(0) if still running

  int port() const { return port_; }
  int metrics_port() const { return metrics_->port(); }

  // Waits for the initial load; its error if it failed (the server then stays NOT_SERVING).
  absl::Status WaitLoaded();
  // Loads both again and swaps them in; on failure the old ones keep serving.
  absl::Status Reload();
  // Health NOT_SERVING; requests are still served (load balancers take the replica out).
  void BeginDrain();
  // Stops taking RPCs, lets in-flight ones finish for up to `grace`, then cancels the rest.
  void Shutdown(std::chrono::milliseconds grace);
  void Wait();

 private:
  VicxServer() = default;
  void SetServing(bool serving);

  ServerOptions options_;
  std::unique_ptr<ServerMetrics> metrics_;
  std::unique_ptr<WindowBatcher> batcher_;
  std::unique_ptr<TranslatorService> service_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
  std::mutex reload_mu_;  // one reload at a time
  std::mutex load_mu_;
  std::condition_variable load_cv_;
  bool load_done_ = false;
  absl::Status load_status_;
  std::thread loader_;
  bool shut_down_ = false;  // draining or stopped: health stays NOT_SERVING
  bool stopped_ = false;
};

}  // namespace vicx::server
