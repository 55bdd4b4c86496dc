// The server's Prometheus metrics, served as text at /metrics on their own HTTP port.
//
// Histograms (not summaries) so that percentiles aggregate across replicas; request counts by
// method and gRPC status code; per-stage latency; in-flight requests and queued model windows;
// the model batch size; and what is loaded (store size, model id) for dashboards and alerts.
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"

#include "server/metrics_http.h"

namespace prometheus {
class Registry;
class Counter;
class Gauge;
class Histogram;
template <typename T>
class Family;
}  // namespace prometheus

namespace vicx::server {

class ServerMetrics {
 public:
  // Serves /metrics on `listen` ("host:port"; port 0 picks a free one).
  static absl::StatusOr<std::unique_ptr<ServerMetrics>> Start(const std::string& listen);
  // Metrics that are recorded but not served (tests, or --metrics-listen "").
  static std::unique_ptr<ServerMetrics> Unserved();
  ~ServerMetrics();

  int port() const { return port_; }  // 0 when unserved

  void Request(const std::string& method, const std::string& code, double seconds);
  // stage: decode, encode, retrieve, queue, model, total.
  void Stage(const std::string& stage, double seconds);
  void InFlight(int delta);
  void QueueWindows(int windows);
  void Batch(int windows);
  void Loaded(const std::string& model_id, const std::string& store_id, int64_t entries,
              int shards);
  void Reload(bool ok);

 private:
  ServerMetrics();
  std::shared_ptr<prometheus::Registry> registry_;
  std::unique_ptr<MetricsHttpServer> http_;
  int port_ = 0;
  prometheus::Family<prometheus::Counter>* requests_ = nullptr;
  prometheus::Family<prometheus::Histogram>* request_seconds_ = nullptr;
  prometheus::Family<prometheus::Histogram>* stage_seconds_ = nullptr;
  prometheus::Gauge* in_flight_ = nullptr;
  prometheus::Gauge* queue_windows_ = nullptr;
  prometheus::Histogram* batch_windows_ = nullptr;
  prometheus::Gauge* store_entries_ = nullptr;
  prometheus::Gauge* store_shards_ = nullptr;
  prometheus::Family<prometheus::Gauge>* model_info_ = nullptr;
  prometheus::Gauge* current_info_ = nullptr;
  prometheus::Family<prometheus::Counter>* reloads_ = nullptr;
};

}  // namespace vicx::server
