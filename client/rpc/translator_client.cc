#include "client/rpc/translator_client.h"

#include <random>
#include <thread>

#include "absl/strings/str_cat.h"
#include "core/base/file_util.h"
#include "proto/frame_codec.h"

namespace vicx {

namespace pb = vicx::v1;

absl::Status FromGrpc(const grpc::Status& st) {
  if (st.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(st.error_code()), st.error_message());
}

absl::StatusOr<std::unique_ptr<TranslatorClient>> TranslatorClient::Connect(ClientOptions o) {
  if (o.address.empty())
    return absl::InvalidArgumentError("--server: an address host:port is required");
  if (o.max_attempts < 1) return absl::InvalidArgumentError("max_attempts: must be >= 1");
  std::shared_ptr<grpc::ChannelCredentials> creds;
  if (o.tls_ca_file.empty()) {
    creds = grpc::InsecureChannelCredentials();
  } else {
    auto ca = ReadFile(o.tls_ca_file);
    if (!ca.ok())
      return absl::InvalidArgumentError(absl::StrCat("--tls-ca: ", ca.status().message()));
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = *ca;
    creds = grpc::SslCredentials(ssl);
  }
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, 30000);
  args.SetInt(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 10000);
  args.SetInt(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 0);
  // Per-call balancing over every address the name resolves to (a headless Kubernetes Service
  // lists each server pod); with one address this is the same as the default pick_first.
  args.SetLoadBalancingPolicyName("round_robin");
  args.SetMaxReceiveMessageSize(o.max_message_bytes);
  args.SetMaxSendMessageSize(o.max_message_bytes);
  if (!o.tls_server_name.empty()) args.SetSslTargetNameOverride(o.tls_server_name);
  std::unique_ptr<TranslatorClient> c(new TranslatorClient());
  c->channel_ = grpc::CreateCustomChannel(o.address, creds, args);
  c->stub_ = pb::Translator::NewStub(c->channel_);
  c->options_ = std::move(o);
  return c;
}

std::unique_ptr<grpc::ClientContext> TranslatorClient::NewContext() const {
  auto ctx = std::make_unique<grpc::ClientContext>();
  ctx->set_deadline(std::chrono::system_clock::now() + options_.deadline);
  if (!options_.auth_token.empty()) {
    ctx->AddMetadata("authorization", "Bearer " + options_.auth_token);
  }
  return ctx;
}

template <typename Req, typename Resp, typename Fn>
absl::StatusOr<Resp> TranslatorClient::Call(const Req& request, Fn&& fn) {
  thread_local std::mt19937 rng(std::random_device{}());
  auto backoff = options_.initial_backoff;
  for (int attempt = 1;; ++attempt) {
    auto ctx = NewContext();
    Resp resp;
    const grpc::Status st = fn(ctx.get(), request, &resp);
    if (st.ok()) return resp;
    const bool retryable =
        st.error_code() == grpc::StatusCode::UNAVAILABLE ||
        (options_.retry_server_cancelled && st.error_code() == grpc::StatusCode::CANCELLED);
    if (!retryable || attempt >= options_.max_attempts) {
      return FromGrpc(st);
    }
    // Full jitter: clients that failed together do not retry together.
    std::uniform_int_distribution<int64_t> jitter(0, backoff.count());
    std::this_thread::sleep_for(std::chrono::milliseconds(jitter(rng)));
    backoff = std::min(backoff * 2, options_.max_backoff);
  }
}

absl::Status WaitForHealthServing(grpc::Channel* channel, const std::string& service,
                                  const std::string& address, std::chrono::milliseconds timeout) {
  auto health = grpc::health::v1::Health::NewStub(
      std::shared_ptr<grpc::Channel>(channel, [](grpc::Channel*) {}));
  const auto until = std::chrono::steady_clock::now() + timeout;
  auto backoff = std::chrono::milliseconds(20);
  std::string last = "no answer";
  while (true) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
    grpc::health::v1::HealthCheckRequest req;
    req.set_service(service);
    grpc::health::v1::HealthCheckResponse resp;
    const grpc::Status st = health->Check(&ctx, req, &resp);
    if (st.ok() && resp.status() == grpc::health::v1::HealthCheckResponse::SERVING) {
      return absl::OkStatus();
    }
    last = st.ok() ? grpc::health::v1::HealthCheckResponse::ServingStatus_Name(resp.status())
                   : st.error_message();
    if (std::chrono::steady_clock::now() + backoff >= until) {
      return absl::UnavailableError(absl::StrCat(address, " is not SERVING ", service, " after ",
                                                 timeout.count(), " ms (last: ", last, ")"));
    }
    std::this_thread::sleep_for(backoff);
    backoff = std::min(backoff * 2, std::chrono::milliseconds(1000));
  }
}

absl::Status TranslatorClient::WaitForServing(std::chrono::milliseconds timeout) {
  return WaitForHealthServing(channel_.get(), "vicx.v1.Translator", options_.address, timeout);
}

absl::StatusOr<pb::TranslateVideoResponse> TranslatorClient::TranslateVideo(
    const pb::TranslateVideoRequest& request) {
  return Call<pb::TranslateVideoRequest, pb::TranslateVideoResponse>(
      request, [this](grpc::ClientContext* c, const auto& q, auto* r) {
        return stub_->TranslateVideo(c, q, r);
      });
}

absl::StatusOr<pb::RetrieveRefsResponse> TranslatorClient::RetrieveRefs(
    const pb::RetrieveRefsRequest& request) {
  return Call<pb::RetrieveRefsRequest, pb::RetrieveRefsResponse>(
      request, [this](grpc::ClientContext* c, const auto& q, auto* r) {
        return stub_->RetrieveRefs(c, q, r);
      });
}

absl::StatusOr<pb::GetInfoResponse> TranslatorClient::GetInfo() {
  return Call<pb::GetInfoRequest, pb::GetInfoResponse>(
      pb::GetInfoRequest(),
      [this](grpc::ClientContext* c, const auto& q, auto* r) { return stub_->GetInfo(c, q, r); });
}

absl::StatusOr<pb::ReloadResponse> TranslatorClient::Reload() {
  return Call<pb::ReloadRequest, pb::ReloadResponse>(
      pb::ReloadRequest(),
      [this](grpc::ClientContext* c, const auto& q, auto* r) { return stub_->Reload(c, q, r); });
}

absl::StatusOr<std::vector<RobotState>> TranslatorClient::Translate(
    const std::vector<Image>& frames, const pb::TranslateOptions& options,
    pb::ImageEncoding encoding, const std::vector<Image>* masks) {
  pb::TranslateVideoRequest req;
  *req.mutable_options() = options;
  if (absl::Status st = EncodeFrames(frames, encoding, req.mutable_frames(), masks); !st.ok()) {
    return st;
  }
  auto resp = TranslateVideo(req);
  if (!resp.ok()) return resp.status();
  std::vector<RobotState> out;
  for (const auto& s : resp->states()) out.push_back({s.x(), s.y(), s.z(), s.gripper()});
  return out;
}

}  // namespace vicx
