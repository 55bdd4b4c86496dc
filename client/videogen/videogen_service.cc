#include "client/videogen/videogen_service.h"

#include <spdlog/spdlog.h>

#include "client/rpc/planner_wire.h"

namespace vicx {
namespace {

namespace pb = vicx::v1;

grpc::Status ToGrpc(const absl::Status& s) {
  grpc::StatusCode code = grpc::StatusCode::INTERNAL;
  switch (s.code()) {
    case absl::StatusCode::kInvalidArgument:
      code = grpc::StatusCode::INVALID_ARGUMENT;
      break;
    case absl::StatusCode::kFailedPrecondition:
      code = grpc::StatusCode::FAILED_PRECONDITION;
      break;
    case absl::StatusCode::kResourceExhausted:
      code = grpc::StatusCode::RESOURCE_EXHAUSTED;
      break;
    default:
      break;
  }
  return grpc::Status(code, std::string(s.message()));
}

}  // namespace

VideogenService::VideogenService(OracleOptions options, int max_concurrent)
    : options_(std::move(options)), max_concurrent_(max_concurrent) {}

absl::StatusOr<std::unique_ptr<OraclePlanner>> VideogenService::Take() {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [&] { return !idle_.empty() || created_ < max_concurrent_; });
  if (!idle_.empty()) {
    std::unique_ptr<OraclePlanner> p = std::move(idle_.back());
    idle_.pop_back();
    return p;
  }
  ++created_;
  lock.unlock();
  auto p = OraclePlanner::Create(options_);
  if (!p.ok()) {
    std::lock_guard<std::mutex> relock(mu_);
    --created_;
    cv_.notify_one();
  }
  return p;
}

void VideogenService::Give(std::unique_ptr<OraclePlanner> p) {
  std::lock_guard<std::mutex> lock(mu_);
  idle_.push_back(std::move(p));
  cv_.notify_one();
}

grpc::Status VideogenService::Generate(grpc::ServerContext*, const vicx::v1::GenerateRequest* q,
                                       vicx::v1::GenerateResponse* resp) {
  sim::Snapshot snap;
  auto req = FromGenerateRequest(*q, &snap);
  if (!req.ok()) return ToGrpc(req.status());
  if (req->snapshot == nullptr) {
    return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                        "oracle_snapshot: required (vicx-videogen continues the client's "
                        "simulation; it is not a video model)");
  }
  if (req->task.empty()) return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "task: required");
  auto planner = Take();
  if (!planner.ok()) return ToGrpc(planner.status());
  auto plan = (*planner)->Plan(*req);
  Give(std::move(*planner));
  if (!plan.ok()) {
    spdlog::warn("Generate {} seed {} cycle {}: {}", req->task, req->seed, req->cycle,
                 plan.status().ToString());
    return ToGrpc(plan.status());
  }
  const pb::ImageEncoding enc = q->frame_encoding() == pb::IMAGE_ENCODING_RAW_RGB8
                                    ? pb::IMAGE_ENCODING_RAW_RGB8
                                    : pb::IMAGE_ENCODING_PNG;
  auto out = ToGenerateResponse(*plan, enc);
  if (!out.ok()) return ToGrpc(out.status());
  *resp = std::move(*out);
  return grpc::Status::OK;
}

}  // namespace vicx
