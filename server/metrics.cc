#include "server/metrics.h"

#include <prometheus/counter.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>
#include <prometheus/text_serializer.h>

namespace vicx::server {
namespace {

// Seconds: 0.5 ms .. 10 s, roughly x2 apart (a 25-frame translation takes a few ms here).
const prometheus::Histogram::BucketBoundaries& LatencyBuckets() {
  static const auto* b = new prometheus::Histogram::BucketBoundaries{
      0.0005, 0.001, 0.002, 0.004, 0.008, 0.016, 0.032, 0.064, 0.128, 0.256, 0.512, 1, 2, 5, 10};
  return *b;
}

}  // namespace

ServerMetrics::ServerMetrics() : registry_(std::make_shared<prometheus::Registry>()) {
  using namespace prometheus;
  requests_ = &BuildCounter()
                   .Name("vicx_requests_total")
                   .Help("RPCs answered, by method and gRPC status code")
                   .Register(*registry_);
  request_seconds_ = &BuildHistogram()
                          .Name("vicx_request_seconds")
                          .Help("RPC latency in the server, by method")
                          .Register(*registry_);
  stage_seconds_ = &BuildHistogram()
                        .Name("vicx_stage_seconds")
                        .Help(
                            "Time per translation stage (decode, segment, encode, retrieve, queue, "
                            "model, total)")
                        .Register(*registry_);
  in_flight_ = &BuildGauge()
                    .Name("vicx_requests_in_flight")
                    .Help("RPCs being served now")
                    .Register(*registry_)
                    .Add({});
  queue_windows_ = &BuildGauge()
                        .Name("vicx_model_queue_windows")
                        .Help("Model windows waiting for a batch")
                        .Register(*registry_)
                        .Add({});
  batch_windows_ = &BuildHistogram()
                        .Name("vicx_model_batch_windows")
                        .Help("Windows per engine call")
                        .Register(*registry_)
                        .Add({}, Histogram::BucketBoundaries{1, 2, 4, 8, 16, 32, 64});
  store_entries_ = &BuildGauge()
                        .Name("vicx_store_entries")
                        .Help("Reference entries in the loaded store")
                        .Register(*registry_)
                        .Add({});
  store_shards_ = &BuildGauge()
                       .Name("vicx_store_shards")
                       .Help("Shards of the loaded store")
                       .Register(*registry_)
                       .Add({});
  model_info_ = &BuildGauge()
                     .Name("vicx_model_info")
                     .Help("1 for the loaded model and store")
                     .Register(*registry_);
  reloads_ = &BuildCounter()
                  .Name("vicx_reloads_total")
                  .Help("Reloads of the model and store, by result")
                  .Register(*registry_);
}

ServerMetrics::~ServerMetrics() = default;

std::unique_ptr<ServerMetrics> ServerMetrics::Unserved() {
  return std::unique_ptr<ServerMetrics>(new ServerMetrics());
}

absl::StatusOr<std::unique_ptr<ServerMetrics>> ServerMetrics::Start(const std::string& listen) {
  std::unique_ptr<ServerMetrics> m(new ServerMetrics());
  std::shared_ptr<prometheus::Registry> registry = m->registry_;
  auto http = MetricsHttpServer::Start(
      listen, [registry] { return prometheus::TextSerializer().Serialize(registry->Collect()); });
  if (!http.ok()) return http.status();
  m->http_ = std::move(*http);
  m->port_ = m->http_->port();
  return m;
}

void ServerMetrics::Request(const std::string& method, const std::string& code, double seconds) {
  requests_->Add({{"method", method}, {"code", code}}).Increment();
  request_seconds_->Add({{"method", method}}, LatencyBuckets()).Observe(seconds);
}

void ServerMetrics::Stage(const std::string& stage, double seconds) {
  stage_seconds_->Add({{"stage", stage}}, LatencyBuckets()).Observe(seconds);
}

void ServerMetrics::InFlight(int delta) { in_flight_->Increment(delta); }
void ServerMetrics::QueueWindows(int windows) { queue_windows_->Set(windows); }
void ServerMetrics::Batch(int windows) { batch_windows_->Observe(windows); }

void ServerMetrics::Loaded(const std::string& model_id, const std::string& store_id,
                           int64_t entries, int shards) {
  store_entries_->Set(double(entries));
  store_shards_->Set(shards);
  if (current_info_ != nullptr) model_info_->Remove(current_info_);
  current_info_ = &model_info_->Add({{"model_id", model_id}, {"store_id", store_id}});
  current_info_->Set(1);
}

void ServerMetrics::Reload(bool ok) {
  reloads_->Add({{"result", ok ? "ok" : "failed"}}).Increment();
}

}  // namespace vicx::server
