// vicx-videogen's service: the oracle planner behind the vicx.v1.VideoPlanner contract, so the
// default setup runs the paper's three parties (simulation client, video endpoint, translation
// server) over real sockets.
//
// The oracle needs the client's simulator snapshot (GenerateRequest.oracle_snapshot); a request
// without one is FAILED_PRECONDITION (this endpoint is not a video model). Each request takes an
// oracle from a pool (an oracle owns its scenes and GL context; one request at a time uses it),
// so --max-concurrent requests plan in parallel and more wait.
#pragma once

#include <condition_variable>
#include <memory>
#include <mutex>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "client/loop/oracle_planner.h"
#include "vicx/v1/planner.grpc.pb.h"

namespace vicx {

class VideogenService final : public vicx::v1::VideoPlanner::Service {
 public:
  VideogenService(OracleOptions options, int max_concurrent);
  grpc::Status Generate(grpc::ServerContext* context, const vicx::v1::GenerateRequest* request,
                        vicx::v1::GenerateResponse* response) override;

 private:
  absl::StatusOr<std::unique_ptr<OraclePlanner>> Take();
  void Give(std::unique_ptr<OraclePlanner> p);

  const OracleOptions options_;
  const int max_concurrent_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::unique_ptr<OraclePlanner>> idle_;
  int created_ = 0;
};

}  // namespace vicx
