// TranslateStream on gRPC's callback API. Reads and writes complete as callbacks; the stream's
// work (decoding, the translation, which waits on the batcher) runs on a thread of its own, one
// of the service's StreamWorkers, which waits for each message and each write with a timeout.
// So a client that goes quiet, or stops reading its answers, cannot hold the stream: at the
// request cap, or after the idle limit without a message, the stream is finished with
// DEADLINE_EXCEEDED and its admission slot is freed when gRPC reports it done.
#include <chrono>
#include <condition_variable>
#include <future>
#include <mutex>
#include <optional>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/base/status_macros.h"
#include "server/service_call.h"

namespace vicx::server {
namespace {

namespace pb = vicx::v1;

}  // namespace

class TranslatorService::StreamReactor final
    : public grpc::ServerBidiReactor<pb::TranslateStreamRequest, pb::TranslateStreamResponse> {
 public:
  StreamReactor(TranslatorService* svc, grpc::CallbackServerContext* ctx)
      : svc_(svc), call_(svc, ctx, "TranslateStream") {
    if (absl::Status st = call_.Begin(); !st.ok()) {  // refused before any thread or read
      Finish(call_.Finish(st));
      return;
    }
    work_ = svc_->stream_workers_.Run([this] { Finish(call_.Finish(Run())); });
  }

  void OnReadDone(bool ok) override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      (ok ? has_message_ : input_closed_) = true;
    }
    cv_.notify_all();
  }
  void OnWriteDone(bool ok) override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      writing_ = false;
      write_failed_ |= !ok;
    }
    cv_.notify_all();
  }
  void OnCancel() override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      cancelled_ = true;
    }
    cv_.notify_all();
  }
  // Every operation has completed, Finish included: the work has returned or is returning.
  void OnDone() override {
    if (work_.valid()) work_.wait();
    delete this;
  }

 private:
  using Steady = std::chrono::steady_clock;

  // The stream, from the first message to the last state; the status it is finished with.
  absl::Status Run() {
    VICX_ASSIGN_OR_RETURN(std::optional<pb::TranslateStreamRequest> msg, Next());
    if (!msg) return absl::InvalidArgumentError("frames: the stream has no messages");
    const ServingBundle& b = call_.bundle();
    VICX_ASSIGN_OR_RETURN(const TranslateOptions opts, svc_->ParseOptions(msg->options(), b));
    VICX_ASSIGN_OR_RETURN(const Segmenter seg,
                          Segmenter::FromOptions(msg->options(), svc_->limits(), b.segmenter));
    std::optional<ImageSize> size;   // of frames[0]: every frame's
    DecodeBudget::Reservation held;  // grows with the frames the stream keeps; given back last
    BatchRunner runner(svc_->batcher_, call_);
    VICX_ASSIGN_OR_RETURN(std::unique_ptr<StreamTranslation> translation,
                          b.translator->StartStream(opts, &runner));
    while (msg) {
      VICX_RETURN_IF_ERROR(call_.Alive());
      const int first = translation->frames();
      const int max_frames = svc_->limits().max_frames;
      if (first + msg->frames_size() > max_frames) {
        return absl::InvalidArgumentError(absl::StrCat(
            "frames: more than ", max_frames, " frames in the stream (the server's limit)"));
      }
      if (!size && msg->frames_size() > 0) {
        VICX_ASSIGN_OR_RETURN(size, FrameSize(msg->frames(0), svc_->limits().max_side,
                                              absl::StrCat("frames[", first, "]")));
        VICX_ASSIGN_OR_RETURN(held,
                              svc_->decoded_.Reserve(svc_->DecodedBytes(*size, 0, seg.active())));
      }
      if (size) {
        VICX_RETURN_IF_ERROR(held.Grow(svc_->KeptBytes(*size, msg->frames_size())));
      }
      std::vector<Image> frames;
      double decode_ms = 0, segment_ms = 0;  // not reported: a stream's answers carry no timings
      for (int i = 0; i < msg->frames_size(); ++i) {
        VICX_ASSIGN_OR_RETURN(Image img, svc_->ArmOnlyFrame(msg->frames(i), first + i, *size, seg,
                                                            b.translator->encoder().reads_mask(),
                                                            &decode_ms, &segment_ms));
        frames.push_back(std::move(img));
      }
      const int emitted = translation->emitted();
      VICX_ASSIGN_OR_RETURN(const std::vector<RobotState> states,
                            translation->Push(std::move(frames)));
      call_.Note(translation->frames(), opts.num_refs);
      VICX_RETURN_IF_ERROR(Send(emitted, states, b.model_id));
      VICX_ASSIGN_OR_RETURN(msg, Next());
    }
    const int emitted = translation->emitted();
    VICX_ASSIGN_OR_RETURN(const std::vector<RobotState> rest, translation->Close());
    return Send(emitted, rest, b.model_id);
  }

  // The client's next message; nullopt once it has half-closed the stream. DEADLINE_EXCEEDED at
  // the request cap or when none came within the idle limit, CANCELLED once the caller is gone.
  absl::StatusOr<std::optional<pb::TranslateStreamRequest>> Next() {
    StartRead(&incoming_);
    std::unique_lock<std::mutex> lock(mu_);
    const auto idle_end = Steady::now() + svc_->options_.stream_idle_time;
    cv_.wait_until(lock, std::min(idle_end, CapAsSteady()),
                   [this] { return has_message_ || input_closed_ || cancelled_; });
    if (cancelled_) return absl::CancelledError("TranslateStream: cancelled");
    if (has_message_) {
      has_message_ = false;
      return std::optional<pb::TranslateStreamRequest>(std::move(incoming_));
    }
    if (input_closed_) return std::optional<pb::TranslateStreamRequest>();
    return Steady::now() >= CapAsSteady()
               ? CapPassed()
               : absl::DeadlineExceededError(absl::StrCat("TranslateStream: no message for ",
                                                          svc_->options_.stream_idle_time.count(),
                                                          " ms (the server's idle limit)"));
  }

  // The states that became final, as one message, written before the next is read (within the
  // request cap: a client that stops reading its answers cannot hold the stream either).
  absl::Status Send(int first, const std::vector<RobotState>& states, const std::string& model) {
    if (states.empty()) return absl::OkStatus();
    outgoing_.Clear();
    outgoing_.set_first_frame(uint32_t(first));
    outgoing_.set_model_id(model);
    for (const RobotState& s : states) SetState(s, outgoing_.add_states());
    {
      std::lock_guard<std::mutex> lock(mu_);
      writing_ = true;
    }
    StartWrite(&outgoing_);
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_until(lock, CapAsSteady(), [this] { return !writing_ || cancelled_; });
    if (cancelled_ || write_failed_) {
      return absl::CancelledError("TranslateStream: the caller went away");
    }
    if (writing_) return CapPassed();
    return absl::OkStatus();
  }

  absl::Status CapPassed() const {
    return absl::DeadlineExceededError(
        absl::StrCat("TranslateStream: deadline exceeded (the caller's, or the server's cap of ",
                     svc_->options_.max_request_time.count(), " ms)"));
  }

  // The request's cap (or the caller's deadline) on the clock the waits use.
  Steady::time_point CapAsSteady() const {
    const auto left = call_.deadline() - Call::Clock::now();
    return Steady::now() + std::chrono::duration_cast<Steady::duration>(left);
  }

  TranslatorService* const svc_;
  Call call_;
  std::future<void> work_;  // ready once the work has returned
  std::mutex mu_;
  std::condition_variable cv_;
  // Each read and write completes before the next starts; the buffers are gRPC's meanwhile.
  pb::TranslateStreamRequest incoming_;
  pb::TranslateStreamResponse outgoing_;
  bool has_message_ = false, input_closed_ = false;
  bool writing_ = false, write_failed_ = false, cancelled_ = false;
};

grpc::ServerBidiReactor<pb::TranslateStreamRequest, pb::TranslateStreamResponse>*
TranslatorService::TranslateStream(grpc::CallbackServerContext* ctx) {
  return new StreamReactor(this, ctx);
}

}  // namespace vicx::server
