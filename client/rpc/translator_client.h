// TranslatorClient: the C++ client of vicx-server (vicx.v1.Translator).
//
// One channel with keepalive; every call gets a deadline; UNAVAILABLE (server restarting,
// connection refused, draining) is retried with exponential backoff and jitter, nothing else is
// (a retried INVALID_ARGUMENT would fail again, a retried DEADLINE_EXCEEDED would double the
// load on a slow server), except CANCELLED from a server shutting down when the caller opts in.
// WaitForServing polls grpc.health.v1 until the server reports SERVING.
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "core/image/image.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "vicx/v1/translator.grpc.pb.h"

namespace vicx {

struct ClientOptions {
  std::string address;                        // host:port
  std::string tls_ca_file;                    // PEM roots; set to use TLS
  std::string tls_server_name;                // overrides the name checked against the certificate
  std::string auth_token;                     // sent as "authorization: Bearer ..." when set
  std::chrono::milliseconds deadline{10000};  // per attempt
  int max_attempts = 4;                       // 1: no retries
  // Also retry CANCELLED that this client did not ask for: what a call in flight gets from a
  // server that is shutting down. For callers whose calls are idempotent (vicx eval).
  bool retry_server_cancelled = false;
  std::chrono::milliseconds initial_backoff{100}, max_backoff{2000};
  int max_message_bytes = 64 << 20;
};

class TranslatorClient {
 public:
  static absl::StatusOr<std::unique_ptr<TranslatorClient>> Connect(ClientOptions options);

  // Health SERVING for vicx.v1.Translator within `timeout`, or why not.
  absl::Status WaitForServing(std::chrono::milliseconds timeout);

  absl::StatusOr<vicx::v1::TranslateVideoResponse> TranslateVideo(
      const vicx::v1::TranslateVideoRequest& request);
  absl::StatusOr<vicx::v1::RetrieveRefsResponse> RetrieveRefs(
      const vicx::v1::RetrieveRefsRequest& request);
  absl::StatusOr<vicx::v1::GetInfoResponse> GetInfo();
  absl::StatusOr<vicx::v1::ReloadResponse> Reload();

  // Convenience: arm-only frames in (sent as PNG, or raw on loopback), one state per frame out.
  // `masks`, when given, are the frames' robot masks, sent with them (Frame.mask).
  absl::StatusOr<std::vector<RobotState>> Translate(
      const std::vector<Image>& frames, const vicx::v1::TranslateOptions& options,
      vicx::v1::ImageEncoding encoding = vicx::v1::IMAGE_ENCODING_PNG,
      const std::vector<Image>* masks = nullptr);

  vicx::v1::Translator::Stub* stub() { return stub_.get(); }
  // A context with the deadline and credentials of one attempt.
  std::unique_ptr<grpc::ClientContext> NewContext() const;

 private:
  TranslatorClient() = default;
  template <typename Req, typename Resp, typename Fn>
  absl::StatusOr<Resp> Call(const Req& request, Fn&& fn);

  ClientOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<vicx::v1::Translator::Stub> stub_;
};

absl::Status FromGrpc(const grpc::Status& st);

// Polls grpc.health.v1 on `channel` until `service` is SERVING, or says what it last saw.
absl::Status WaitForHealthServing(grpc::Channel* channel, const std::string& service,
                                  const std::string& address, std::chrono::milliseconds timeout);

}  // namespace vicx
