// A video planner behind any vicx.v1.VideoPlanner endpoint (grpc://HOST:PORT): vicx-videogen,
// or a wrapper around a real video model.
//
// Each Generate call gets a deadline (video models are slow: 120 s by default); UNAVAILABLE is
// retried with backoff (the endpoint restarting), nothing else is.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "absl/status/statusor.h"
#include "client/rpc/video_planner.h"
#include "vicx/v1/planner.grpc.pb.h"

namespace vicx {

struct GrpcPlannerOptions {
  std::string address;  // host:port
  std::chrono::milliseconds deadline{120000};
  int max_attempts = 3;
  std::chrono::milliseconds max_backoff{2000};
  // Frames asked for raw (RAW_RGB8) instead of PNG: for an endpoint on loopback.
  bool raw_frames = false;
};

class GrpcPlanner : public VideoPlanner {
 public:
  static absl::StatusOr<std::unique_ptr<GrpcPlanner>> Connect(const GrpcPlannerOptions& options);
  absl::StatusOr<PlanVideo> Plan(const PlanRequest& request) override;
  // grpc.health.v1 SERVING for vicx.v1.VideoPlanner within `timeout`.
  absl::Status WaitForServing(std::chrono::milliseconds timeout);

 private:
  GrpcPlanner() = default;
  GrpcPlannerOptions o_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<vicx::v1::VideoPlanner::Stub> stub_;
};

}  // namespace vicx
