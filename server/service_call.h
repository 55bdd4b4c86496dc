// What every RPC of the Translator service shares, for translator_service.cc and
// translate_stream.cc (not a public header): a Call from admission to its log line, the model
// windows of a request on the batcher, and the conversions to the wire.
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"
#include "core/translator/translator.h"
#include "server/translator_service.h"
#include "vicx/v1/translator.pb.h"

namespace vicx::server {

grpc::Status ToGrpc(const absl::Status& st);
double MsSince(std::chrono::steady_clock::time_point t0);
void SetState(const RobotState& s, vicx::v1::RobotState* out);

// One RPC from admission to its log line. Finish() records the status; the destructor records
// metrics and logs, and frees the admission slot.
class TranslatorService::Call {
 public:
  using Clock = std::chrono::system_clock;  // gRPC deadlines are system_clock time points

  Call(TranslatorService* svc, grpc::ServerContextBase* ctx, const char* method);
  ~Call();
  Call(const Call&) = delete;
  Call& operator=(const Call&) = delete;

  // Authentication, admission and a loaded bundle; OK or why not.
  absl::Status Begin();
  // DEADLINE_EXCEEDED once the request cap (or the caller's deadline) has passed, CANCELLED
  // once the caller went away.
  absl::Status Alive() const;
  grpc::Status Finish(const absl::Status& st);

  const ServingBundle& bundle() const { return *bundle_; }
  Clock::time_point deadline() const { return deadline_; }
  grpc::ServerContextBase* context() const { return ctx_; }
  const char* method() const { return method_; }
  void Note(int frames, int refs) {
    frames_ = frames;
    refs_ = refs;
  }

 private:
  TranslatorService* svc_;
  grpc::ServerContextBase* ctx_;
  const char* method_;
  std::chrono::steady_clock::time_point start_;
  Clock::time_point deadline_;
  int token_ = -1;      // which of the server's tokens the caller sent (-1: none matched)
  std::string client_;  // what the per-client share counts by; empty: not counted
  bool admitted_ = false, within_share_ = true;
  std::shared_ptr<const ServingBundle> bundle_;
  grpc::Status status_;
  int frames_ = 0, refs_ = -1;
};

// A request's model windows on the server's batcher, with the request's deadline and caller:
// what the translator runs its windows on.
class TranslatorService::BatchRunner final : public WindowRunner {
 public:
  BatchRunner(WindowBatcher* batcher, const Call& call,
              WindowBatcher::Announcement coming = WindowBatcher::Announcement())
      : batcher_(batcher), call_(call), coming_(std::move(coming)) {}

  absl::Status Run(std::vector<v2t::Window> windows, std::vector<std::vector<float>>* outputs,
                   TranslateTimings* timings) override;
  absl::Status Alive() const override { return call_.Alive(); }

 private:
  WindowBatcher* const batcher_;
  const Call& call_;
  WindowBatcher::Announcement coming_;
};

}  // namespace vicx::server
