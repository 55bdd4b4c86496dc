#include "server/vicx_server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "core/base/file_util.h"

namespace vicx::server {
namespace {

constexpr char kServiceName[] = "vicx.v1.Translator";

absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> Credentials(const ServerOptions& o) {
  if (o.tls_cert_file.empty() != o.tls_key_file.empty()) {
    return absl::InvalidArgumentError("--tls-cert/--tls-key: give both or neither");
  }
  if (o.tls_cert_file.empty()) return grpc::InsecureServerCredentials();
  auto cert = ReadFile(o.tls_cert_file);
  if (!cert.ok())
    return absl::InvalidArgumentError(absl::StrCat("--tls-cert: ", cert.status().message()));
  auto key = ReadFile(o.tls_key_file);
  if (!key.ok())
    return absl::InvalidArgumentError(absl::StrCat("--tls-key: ", key.status().message()));
  grpc::SslServerCredentialsOptions ssl;
  ssl.pem_key_cert_pairs.push_back({*key, *cert});
  return grpc::SslServerCredentials(ssl);
}

}  // namespace

absl::StatusOr<std::unique_ptr<VicxServer>> VicxServer::Start(ServerOptions options) {
  if (options.bundle.model_dir.empty()) {
    return absl::InvalidArgumentError("--model: a model directory is required");
  }
  if (options.bundle.store_dir.empty()) {
    return absl::InvalidArgumentError("--store: a store directory is required");
  }
  if (options.batcher.max_batch_windows < 1) {
    return absl::InvalidArgumentError("--max-batch-windows: must be >= 1");
  }
  if (options.batcher.max_queue_windows < options.batcher.max_batch_windows) {
    return absl::InvalidArgumentError("--max-queue-windows: must be >= --max-batch-windows");
  }
  std::unique_ptr<VicxServer> s(new VicxServer());
  s->options_ = options;
  auto creds = Credentials(options);
  if (!creds.ok()) return creds.status();
  if (options.metrics_listen.empty()) {
    s->metrics_ = ServerMetrics::Unserved();
  } else {
    auto m = ServerMetrics::Start(options.metrics_listen);
    if (!m.ok()) return m.status();
    s->metrics_ = std::move(*m);
  }
  ServerMetrics* metrics = s->metrics_.get();
  s->batcher_ = std::make_unique<WindowBatcher>(
      options.batcher, BatcherHooks{[metrics](int w) { metrics->Batch(w); },
                                    [metrics](int q) { metrics->QueueWindows(q); }});
  VicxServer* self = s.get();
  s->service_ = std::make_unique<TranslatorService>(options.service, s->batcher_.get(), metrics,
                                                    [self] { return self->Reload(); });

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(options.listen, *creds, &s->port_);
  builder.RegisterService(s->service_.get());
  builder.SetMaxReceiveMessageSize(options.max_message_bytes);
  builder.SetMaxSendMessageSize(options.max_message_bytes);
  // A sync-server RPC holds a thread while it runs: room for every admitted RPC plus the
  // pollers, so that the admission limit (a clear RESOURCE_EXHAUSTED) is what callers meet,
  // not gRPC's own thread quota.
  constexpr int kPollers = 2;
  grpc::ResourceQuota quota("vicx-server");
  quota.SetMaxThreads(options.service.max_in_flight + 2 * kPollers + 2);
  builder.SetResourceQuota(quota);
  // gRPC starts a thread for each RPC that finds no idle one and ends threads that poll without
  // work; OpenCV's thread-local buffers, made by each thread that decodes, are not freed when a
  // thread ends. So the threads are kept: a thread that finishes an RPC polls again (up to one
  // per admitted RPC) and a polling thread does not time out, and the threads stay at the most
  // ever needed at once instead of being started anew for every burst.
  builder.SetSyncServerOption(grpc::ServerBuilder::SyncServerOption::MIN_POLLERS, 1);
  builder.SetSyncServerOption(grpc::ServerBuilder::SyncServerOption::MAX_POLLERS,
                              options.service.max_in_flight + kPollers);
  builder.SetSyncServerOption(grpc::ServerBuilder::SyncServerOption::CQ_TIMEOUT_MSEC,
                              24 * 3600 * 1000);
  s->server_ = builder.BuildAndStart();
  if (s->server_ == nullptr || s->port_ == 0) {
    return absl::UnavailableError(absl::StrCat("--listen: cannot listen on ", options.listen));
  }
  s->SetServing(false);
  spdlog::info("vicx-server listening on port {} ({}), metrics on port {}", s->port_,
               options.tls_cert_file.empty() ? "plaintext" : "TLS", s->metrics_->port());

  s->loader_ = std::thread([self] {
    const absl::Status st = self->Reload();
    std::lock_guard<std::mutex> lock(self->load_mu_);
    self->load_done_ = true;
    self->load_status_ = st;
    self->load_cv_.notify_all();
  });
  return s;
}

VicxServer::~VicxServer() {
  Shutdown(std::chrono::milliseconds(0));
  if (loader_.joinable()) loader_.join();
}

absl::Status VicxServer::WaitLoaded() {
  std::unique_lock<std::mutex> lock(load_mu_);
  load_cv_.wait(lock, [this] { return load_done_; });
  return load_status_;
}

void VicxServer::SetServing(bool serving) {
  if (server_ == nullptr) return;
  grpc::HealthCheckServiceInterface* h = server_->GetHealthCheckService();
  if (h == nullptr) return;
  h->SetServingStatus(serving);
  h->SetServingStatus(kServiceName, serving);
}

absl::Status VicxServer::Reload() {
  std::lock_guard<std::mutex> lock(reload_mu_);
  const auto t0 = std::chrono::steady_clock::now();
  auto bundle = LoadServingBundle(options_.bundle);
  if (!bundle.ok()) {
    metrics_->Reload(false);
    const bool serving = service_->bundle() != nullptr;
    spdlog::error("load failed, {}: {}",
                  serving ? "the previous model and store keep serving" : "not serving",
                  std::string(bundle.status().message()));
    return absl::Status(bundle.status().code(),
                        absl::StrCat(serving ? "reload failed (still serving the previous model "
                                               "and store): "
                                             : "load failed: ",
                                     bundle.status().message()));
  }
  const ServingBundle& b = **bundle;
  service_->SetBundle(*bundle);
  metrics_->Reload(true);
  metrics_->Loaded(b.model_id, b.store_id, b.store->size(), b.store->num_shards());
  {
    std::lock_guard<std::mutex> l(load_mu_);
    if (!shut_down_) SetServing(true);
  }
  spdlog::info(
      "serving model {} ({}) with store {} ({}, {} entries in {} shards, {} search), "
      "loaded in {:.0f} ms",
      b.model_id, b.model_dir, b.store_id, b.store_dir, b.store->size(), b.store->num_shards(),
      b.ann ? b.ann->kind() : std::string("exact"),
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  if (b.segmenter != nullptr) {
    spdlog::info("learned arm segmenter {} ({}) segments FULL_SCENE requests",
                 b.segmenter->sha256().substr(0, 16), b.segmenter_dir);
  }
  return absl::OkStatus();
}

void VicxServer::BeginDrain() {
  std::lock_guard<std::mutex> l(load_mu_);
  shut_down_ = true;
  SetServing(false);
}

void VicxServer::Shutdown(std::chrono::milliseconds grace) {
  {
    std::lock_guard<std::mutex> l(load_mu_);
    if (stopped_ || server_ == nullptr) return;  // stopped, or Start failed before serving
    stopped_ = shut_down_ = true;
    SetServing(false);
  }
  server_->Shutdown(std::chrono::system_clock::now() + grace);
  server_->Wait();
}

void VicxServer::Wait() {
  if (server_ != nullptr) server_->Wait();
}

}  // namespace vicx::server
