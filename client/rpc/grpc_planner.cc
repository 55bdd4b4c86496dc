#include "client/rpc/grpc_planner.h"

#include <thread>

#include "absl/strings/str_cat.h"
#include "client/rpc/planner_wire.h"
#include "client/rpc/translator_client.h"
#include "core/base/status_macros.h"

namespace vicx {

absl::StatusOr<std::unique_ptr<GrpcPlanner>> GrpcPlanner::Connect(const GrpcPlannerOptions& o) {
  if (o.address.empty()) return absl::InvalidArgumentError("planner address: empty");
  if (o.max_attempts < 1) return absl::InvalidArgumentError("planner max_attempts: must be >= 1");
  std::unique_ptr<GrpcPlanner> p(new GrpcPlanner());
  p->o_ = o;
  grpc::ChannelArguments args;
  args.SetLoadBalancingPolicyName("round_robin");  // see TranslatorClient
  args.SetMaxReceiveMessageSize(256 << 20);        // 512 full-scene PNG frames fit
  args.SetMaxSendMessageSize(64 << 20);
  p->channel_ = grpc::CreateCustomChannel(o.address, grpc::InsecureChannelCredentials(), args);
  p->stub_ = vicx::v1::VideoPlanner::NewStub(p->channel_);
  return p;
}

absl::StatusOr<PlanVideo> GrpcPlanner::Plan(const PlanRequest& request) {
  VICX_ASSIGN_OR_RETURN(vicx::v1::GenerateRequest req, ToGenerateRequest(request));
  if (o_.raw_frames) req.set_frame_encoding(vicx::v1::IMAGE_ENCODING_RAW_RGB8);
  auto backoff = std::chrono::milliseconds(200);
  for (int attempt = 1;; ++attempt) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + o_.deadline);
    vicx::v1::GenerateResponse resp;
    const grpc::Status st = stub_->Generate(&ctx, req, &resp);
    if (st.ok()) {
      auto plan = FromGenerateResponse(resp);
      if (!plan.ok()) {
        return absl::DataLossError(absl::StrCat("planner ", o_.address,
                                                " sent a bad response: ", plan.status().message()));
      }
      return plan;
    }
    if (st.error_code() != grpc::StatusCode::UNAVAILABLE || attempt >= o_.max_attempts) {
      const absl::Status s = FromGrpc(st);
      return absl::Status(s.code(), absl::StrCat("planner ", o_.address, ": ", s.message()));
    }
    std::this_thread::sleep_for(backoff);
    backoff = std::min(backoff * 2, o_.max_backoff);
  }
}

absl::Status GrpcPlanner::WaitForServing(std::chrono::milliseconds timeout) {
  return WaitForHealthServing(channel_.get(), "vicx.v1.VideoPlanner", o_.address, timeout);
}

}  // namespace vicx
