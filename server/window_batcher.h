// Dynamic batching of model windows across concurrent requests.
//
// The engine's cost per window falls as more windows share one call (the projections become
// larger matrix products), so the server does not run each request's windows alone: requests
// queue their windows here, and model workers take up to `max_batch_windows` windows of queued
// requests at once, waiting at most `max_delay` for a batch to fill. The queue is bounded
// (RESOURCE_EXHAUSTED when full). A worker waits for a batch to fill only when every other
// worker is busy and requests that announced themselves (Announce, at admission) are still on
// their way to the queue: a lone request runs at once and pays no batching delay. A request whose
// deadline passes or whose caller goes away is dropped from the queue before it costs model time.
// Only windows of the same engine share a call, so a hot reload never mixes models. No gRPC here:
// the service adapts its calls to this.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "core/v2t/engine.h"

namespace vicx::server {

struct BatcherOptions {
  int max_batch_windows = 8;  // 1 turns batching off: every request runs alone
  std::chrono::microseconds max_delay{2000};
  int max_queue_windows = 256;
  int workers = 2;  // model threads (each runs one engine call at a time)
};

// Observations for metrics; all optional.
struct BatcherHooks {
  std::function<void(int windows)> on_batch;         // windows in each engine call
  std::function<void(int queued_windows)> on_queue;  // queue depth after every change
};

struct BatchResult {
  std::vector<std::vector<float>> outputs;  // per window, as Engine::Forward
  double queue_ms = 0, model_ms = 0;
};

class WindowBatcher {
 public:
  using Clock = std::chrono::system_clock;  // gRPC deadlines are system_clock time points

  explicit WindowBatcher(BatcherOptions options, BatcherHooks hooks = {});
  ~WindowBatcher();  // finishes the queued work, then joins the workers
  WindowBatcher(const WindowBatcher&) = delete;
  WindowBatcher& operator=(const WindowBatcher&) = delete;

  // Held by a request from admission until its windows are queued (Run releases it).
  class Announcement {
   public:
    Announcement() = default;
    Announcement(Announcement&& o) noexcept : b_(o.b_) { o.b_ = nullptr; }
    Announcement& operator=(Announcement&& o) noexcept {
      if (this != &o) {
        Release();
        b_ = o.b_;
        o.b_ = nullptr;
      }
      return *this;
    }
    ~Announcement() { Release(); }
    void Release();

   private:
    friend class WindowBatcher;
    explicit Announcement(WindowBatcher* b) : b_(b) {}
    WindowBatcher* b_ = nullptr;
  };
  Announcement Announce();

  // Runs `windows` on `engine` (kept alive by the shared_ptr until done), batched with other
  // requests' windows. Blocks until done; returns DEADLINE_EXCEEDED once `deadline` passes and
  // CANCELLED once `cancelled()` returns true (both checked while queued; a batch already
  // running finishes and its result is dropped), RESOURCE_EXHAUSTED if the queue is full, and
  // the engine's error otherwise.
  absl::Status Run(std::shared_ptr<const v2t::Engine> engine, std::vector<v2t::Window> windows,
                   Clock::time_point deadline, const std::function<bool()>& cancelled,
                   BatchResult* result, Announcement* announcement = nullptr);

  const BatcherOptions& options() const { return options_; }
  int queued_windows() const;

 private:
  struct Job;
  void WorkerLoop();
  // Takes the next batch off the queue (lock held): jobs of the front job's engine, in order,
  // while they fit in max_batch_windows (the first always does).
  std::vector<std::shared_ptr<Job>> TakeBatch();

  const BatcherOptions options_;
  const BatcherHooks hooks_;
  mutable std::mutex mu_;
  std::condition_variable work_cv_;  // workers wait for jobs
  std::condition_variable done_cv_;  // callers wait for their job
  std::deque<std::shared_ptr<Job>> queue_;
  int queued_windows_ = 0;
  int announced_ = 0;  // requests announced and not yet queued
  int idle_ = 0;       // workers waiting for work
  bool stopping_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace vicx::server
