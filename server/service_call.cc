#include "server/service_call.h"

#include <algorithm>
#include <utility>

#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "server/auth.h"

namespace vicx::server {
namespace {

namespace pb = vicx::v1;

const char* CodeName(grpc::StatusCode c) {
  switch (c) {
    case grpc::OK:
      return "OK";
    case grpc::CANCELLED:
      return "CANCELLED";
    case grpc::UNKNOWN:
      return "UNKNOWN";
    case grpc::INVALID_ARGUMENT:
      return "INVALID_ARGUMENT";
    case grpc::DEADLINE_EXCEEDED:
      return "DEADLINE_EXCEEDED";
    case grpc::NOT_FOUND:
      return "NOT_FOUND";
    case grpc::ALREADY_EXISTS:
      return "ALREADY_EXISTS";
    case grpc::PERMISSION_DENIED:
      return "PERMISSION_DENIED";
    case grpc::RESOURCE_EXHAUSTED:
      return "RESOURCE_EXHAUSTED";
    case grpc::FAILED_PRECONDITION:
      return "FAILED_PRECONDITION";
    case grpc::ABORTED:
      return "ABORTED";
    case grpc::OUT_OF_RANGE:
      return "OUT_OF_RANGE";
    case grpc::UNIMPLEMENTED:
      return "UNIMPLEMENTED";
    case grpc::INTERNAL:
      return "INTERNAL";
    case grpc::UNAVAILABLE:
      return "UNAVAILABLE";
    case grpc::DATA_LOSS:
      return "DATA_LOSS";
    case grpc::UNAUTHENTICATED:
      return "UNAUTHENTICATED";
    default:
      return "UNKNOWN";
  }
}

}  // namespace

grpc::Status ToGrpc(const absl::Status& st) {
  if (st.ok()) return grpc::Status::OK;
  // absl and gRPC share the canonical code numbering.
  return grpc::Status(static_cast<grpc::StatusCode>(st.code()), std::string(st.message()));
}

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void SetState(const RobotState& s, vicx::v1::RobotState* out) {
  out->set_x(s[0]);
  out->set_y(s[1]);
  out->set_z(s[2]);
  out->set_gripper(s[3]);
}

TranslatorService::Call::Call(TranslatorService* svc, grpc::ServerContextBase* ctx,
                              const char* method)
    : svc_(svc), ctx_(ctx), method_(method), start_(std::chrono::steady_clock::now()) {
  const ServiceOptions& o = svc_->options_;
  const auto cap = Clock::now() + o.max_request_time;
  deadline_ = std::min(ctx->deadline(), cap);
  if (!o.auth_tokens.empty()) {
    const auto& md = ctx_->client_metadata();
    const auto it = md.find("authorization");
    if (it != md.end()) {
      token_ =
          MatchingToken(absl::string_view(it->second.data(), it->second.size()), o.auth_tokens);
    }
  }
  admitted_ = svc_->in_flight_.fetch_add(1) < o.max_in_flight;
  svc_->metrics_->InFlight(1);
  if (o.max_in_flight_per_client > 0 && (o.auth_tokens.empty() || token_ >= 0)) {
    client_ = token_ >= 0 ? absl::StrCat("token #", token_ + 1) : PeerHost(ctx_->peer());
    std::lock_guard<std::mutex> lock(svc_->clients_mu_);
    within_share_ = ++svc_->in_flight_by_client_[client_] <= o.max_in_flight_per_client;
  }
}

TranslatorService::Call::~Call() {
  if (!client_.empty()) {
    std::lock_guard<std::mutex> lock(svc_->clients_mu_);
    if (--svc_->in_flight_by_client_[client_] == 0) svc_->in_flight_by_client_.erase(client_);
  }
  svc_->in_flight_.fetch_sub(1);
  svc_->metrics_->InFlight(-1);
  const double ms = MsSince(start_);
  const char* code = CodeName(status_.error_code());
  svc_->metrics_->Request(method_, code, ms / 1000.0);
  if (status_.ok()) {
    spdlog::info("{} peer={} frames={} refs={} status=OK ms={:.2f}", method_, ctx_->peer(), frames_,
                 refs_, ms);
  } else {
    spdlog::info("{} peer={} frames={} refs={} status={} ms={:.2f} error=\"{}\"", method_,
                 ctx_->peer(), frames_, refs_, code, ms, status_.error_message());
  }
}

absl::Status TranslatorService::Call::Begin() {
  const ServiceOptions& o = svc_->options_;
  if (!o.auth_tokens.empty() && token_ < 0) {
    return absl::UnauthenticatedError(
        "a valid 'authorization: Bearer <token>' metadata entry is required");
  }
  if (!admitted_) {
    return absl::ResourceExhaustedError(absl::StrCat("the server is serving its limit of ",
                                                     o.max_in_flight, " requests; retry later"));
  }
  if (!within_share_) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "this client (", client_, ") has its share of ", o.max_in_flight_per_client, " of the ",
        o.max_in_flight, " requests the server serves at once in flight; retry later"));
  }
  bundle_ = svc_->bundle();
  if (bundle_ == nullptr) return absl::UnavailableError("the model and store are still loading");
  return Alive();
}

absl::Status TranslatorService::Call::Alive() const {
  if (Clock::now() >= deadline_) {
    return absl::DeadlineExceededError(absl::StrCat(method_, ": deadline exceeded"));
  }
  if (ctx_->IsCancelled()) return absl::CancelledError(absl::StrCat(method_, ": cancelled"));
  return absl::OkStatus();
}

grpc::Status TranslatorService::Call::Finish(const absl::Status& st) {
  status_ = ToGrpc(st);
  return status_;
}

absl::Status TranslatorService::BatchRunner::Run(std::vector<v2t::Window> windows,
                                                 std::vector<std::vector<float>>* outputs,
                                                 TranslateTimings* timings) {
  BatchResult r;
  grpc::ServerContextBase* ctx = call_.context();
  VICX_RETURN_IF_ERROR(batcher_->Run(
      call_.bundle().engine, std::move(windows), call_.deadline(),
      [ctx] { return ctx->IsCancelled(); }, &r, &coming_));
  *outputs = std::move(r.outputs);
  timings->queue_ms += r.queue_ms;
  timings->model_ms += r.model_ms;
  return absl::OkStatus();
}

}  // namespace vicx::server
