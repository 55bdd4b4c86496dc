// The vicx.v1.Translator gRPC service over the current serving bundle.
//
// Every RPC: authenticate (when a token is configured), admit (bounded in-flight requests),
// validate the request (INVALID_ARGUMENT naming the field and frame), decode its frames (and
// segment full scenes), then hand them to the translator (core/translator/translator.h), whose
// model windows run on the WindowBatcher with those of concurrent requests; the deadline and the
// caller are checked between stages. One log line and metrics per RPC.
//
// TranslateStream runs on gRPC's callback API (its reads arrive as callbacks, with the work on
// a thread of the stream's own), so that the server, not the client, decides when a stream ends: a
// stream still open at the request cap, or whose client sends nothing for the idle limit, is
// ended with DEADLINE_EXCEEDED and frees its admission slot, whatever the client does.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"
#include "proto/frame_codec.h"
#include "server/decode_budget.h"
#include "server/metrics.h"
#include "server/segmenter.h"
#include "server/serving_bundle.h"
#include "server/stream_workers.h"
#include "server/window_batcher.h"
#include "vicx/v1/translator.grpc.pb.h"

namespace vicx::server {

struct ServiceOptions {
  FrameLimits frames;
  // Bearer tokens, one per client; empty: no authentication.
  std::vector<std::string> auth_tokens;
  int search_threads = 1;  // per request
  int encode_threads = 1;  // per request: threads decoding and encoding its frames
  int overlap = 5;         // frames shared by consecutive model windows
  int max_in_flight = 64;  // RPCs served at once; more get RESOURCE_EXHAUSTED
  // RPCs one client may have in flight (by token, else by address); 0: no share of its own.
  int max_in_flight_per_client = 0;
  // Upper bound on any request's time in the server, whatever deadline the caller set.
  std::chrono::milliseconds max_request_time{30000};
  // Longest a TranslateStream waits for the client's next message.
  std::chrono::milliseconds stream_idle_time{10000};
  // Frames with a longer side are shrunk to it (aspect kept) as they are decoded: the side the
  // translator reads (the store's arm masks and the gripper head are 224 px).
  int frame_side = 224;
  // Bytes of decoded frames held across all requests at once (DecodeBudget).
  int64_t max_decoded_bytes = int64_t(1) << 30;
};

class TranslatorService final : public vicx::v1::Translator::WithCallbackMethod_TranslateStream<
                                    vicx::v1::Translator::Service> {
 public:
  // `batcher` and `metrics` must outlive the service; `reload` re-reads model and store.
  TranslatorService(ServiceOptions options, WindowBatcher* batcher, ServerMetrics* metrics,
                    std::function<absl::Status()> reload);

  void SetBundle(std::shared_ptr<const ServingBundle> bundle);
  std::shared_ptr<const ServingBundle> bundle() const;

  grpc::Status TranslateVideo(grpc::ServerContext* ctx, const vicx::v1::TranslateVideoRequest* req,
                              vicx::v1::TranslateVideoResponse* resp) override;
  grpc::ServerBidiReactor<vicx::v1::TranslateStreamRequest, vicx::v1::TranslateStreamResponse>*
  TranslateStream(grpc::CallbackServerContext* ctx) override;
  grpc::Status RetrieveRefs(grpc::ServerContext* ctx, const vicx::v1::RetrieveRefsRequest* req,
                            vicx::v1::RetrieveRefsResponse* resp) override;
  grpc::Status GetInfo(grpc::ServerContext* ctx, const vicx::v1::GetInfoRequest* req,
                       vicx::v1::GetInfoResponse* resp) override;
  grpc::Status Reload(grpc::ServerContext* ctx, const vicx::v1::ReloadRequest* req,
                      vicx::v1::ReloadResponse* resp) override;

 private:
  class Call;           // one RPC's admission, timing, metrics and log line (service_call.h)
  class BatchRunner;    // a request's model windows on the batcher (service_call.h)
  class StreamReactor;  // one TranslateStream (translate_stream.cc)

  // The request's options as the translator's, checked against the model.
  absl::StatusOr<TranslateOptions> ParseOptions(const vicx::v1::TranslateOptions& o,
                                                const ServingBundle& b) const;
  // Wire frame `index` as the translator reads it: decoded (it must have frames[0]'s size,
  // `first`), segmented to arm-only when `seg` is active, shrunk to frame_side. With `masks`
  // (the model's encoder reads masks) a frame that carries its mask is read as that mask, which
  // says what is robot better than any cut of ours, and a segmented one as the mask `seg`
  // found. The time each part took is added to the sums.
  absl::StatusOr<Image> ArmOnlyFrame(const vicx::v1::Frame& frame, int index, ImageSize first,
                                     const Segmenter& seg, bool masks, double* decode_ms,
                                     double* segment_ms) const;
  // The request's frames, one ArmOnlyFrame at a time (decoding and segmenting timed); what they
  // take is reserved in `held` first.
  absl::StatusOr<std::vector<Image>> ArmOnlyFrames(
      const google::protobuf::RepeatedPtrField<vicx::v1::Frame>& frames, const Segmenter& seg,
      bool masks, const Call& call, vicx::v1::StageTimings* tm, DecodeBudget::Reservation* held);
  // What `frames` frames of `size` take while a request decodes them: one at full size (and a
  // full-size background when segmenting), and KeptBytes.
  int64_t DecodedBytes(ImageSize size, int frames, bool segmented) const;
  // What `frames` frames of `size` take once shrunk to frame_side.
  int64_t KeptBytes(ImageSize size, int frames) const;
  void RecordStages(const vicx::v1::StageTimings& tm, bool segmented) const;
  const FrameLimits& limits() const { return options_.frames; }

  const ServiceOptions options_;
  DecodeBudget decoded_;
  WindowBatcher* const batcher_;
  ServerMetrics* const metrics_;
  const std::function<absl::Status()> reload_;
  std::atomic<int> in_flight_{0};
  std::mutex clients_mu_;
  std::map<std::string, int> in_flight_by_client_;  // only with max_in_flight_per_client
  mutable std::mutex mu_;
  std::shared_ptr<const ServingBundle> bundle_;
  StreamWorkers stream_workers_;  // last: its threads stop before the rest goes
};

}  // namespace vicx::server
