#include "server/window_batcher.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"

namespace vicx::server {
namespace {

double MsBetween(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

}  // namespace

struct WindowBatcher::Job {
  std::shared_ptr<const v2t::Engine> engine;
  std::vector<v2t::Window> windows;
  std::chrono::steady_clock::time_point enqueued;
  // Set by the worker under mu_.
  bool taken = false, done = false;
  absl::Status status;
  BatchResult result;
};

WindowBatcher::WindowBatcher(BatcherOptions options, BatcherHooks hooks)
    : options_(std::move(options)), hooks_(std::move(hooks)) {
  for (int i = 0; i < std::max(options_.workers, 1); ++i) {
    workers_.emplace_back([this] { WorkerLoop(); });
  }
}

WindowBatcher::~WindowBatcher() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  work_cv_.notify_all();
  for (std::thread& t : workers_) t.join();
}

WindowBatcher::Announcement WindowBatcher::Announce() {
  std::lock_guard<std::mutex> lock(mu_);
  ++announced_;
  return Announcement(this);
}

void WindowBatcher::Announcement::Release() {
  if (b_ == nullptr) return;
  {
    std::lock_guard<std::mutex> lock(b_->mu_);
    --b_->announced_;
  }
  b_->work_cv_.notify_all();  // a worker waiting for this request need not wait any longer
  b_ = nullptr;
}

int WindowBatcher::queued_windows() const {
  std::lock_guard<std::mutex> lock(mu_);
  return queued_windows_;
}

absl::Status WindowBatcher::Run(std::shared_ptr<const v2t::Engine> engine,
                                std::vector<v2t::Window> windows, Clock::time_point deadline,
                                const std::function<bool()>& cancelled, BatchResult* result,
                                Announcement* announcement) {
  // However this returns, the request is no longer on its way to the queue.
  struct ReleaseOnExit {
    Announcement* a;
    ~ReleaseOnExit() {
      if (a != nullptr) a->Release();
    }
  } release{announcement};
  if (windows.empty()) {
    result->outputs.clear();
    return absl::OkStatus();
  }
  if (Clock::now() >= deadline)
    return absl::DeadlineExceededError("deadline passed before queueing");
  if (cancelled && cancelled()) return absl::CancelledError("the caller cancelled before queueing");
  auto job = std::make_shared<Job>();
  job->engine = std::move(engine);
  job->windows = std::move(windows);
  job->enqueued = std::chrono::steady_clock::now();
  const int n = int(job->windows.size());
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stopping_) return absl::UnavailableError("the server is shutting down");
    if (queued_windows_ + n > options_.max_queue_windows) {
      return absl::ResourceExhaustedError(
          absl::StrCat("the model queue is full (", queued_windows_, " windows queued, at most ",
                       options_.max_queue_windows, "); retry later"));
    }
    queue_.push_back(job);
    queued_windows_ += n;
    if (announcement != nullptr && announcement->b_ == this) {
      --announced_;  // queued: no longer on its way (released here, under the same lock)
      announcement->b_ = nullptr;
    }
    if (hooks_.on_queue) hooks_.on_queue(queued_windows_);
  }
  work_cv_.notify_all();

  // Wait in short slices so that the deadline and the caller going away are noticed while queued.
  constexpr auto kSlice = std::chrono::milliseconds(5);
  std::unique_lock<std::mutex> lock(mu_);
  while (!job->done) {
    done_cv_.wait_for(lock, kSlice);
    if (job->done || job->taken) continue;  // once running, wait for the result
    absl::Status why;
    if (Clock::now() >= deadline) {
      why = absl::DeadlineExceededError("deadline passed while waiting for the model");
    } else if (cancelled && cancelled()) {
      why = absl::CancelledError("the caller cancelled while waiting for the model");
    } else {
      continue;
    }
    auto it = std::find(queue_.begin(), queue_.end(), job);
    if (it != queue_.end()) {
      queue_.erase(it);
      queued_windows_ -= n;
      if (hooks_.on_queue) hooks_.on_queue(queued_windows_);
    }
    return why;
  }
  if (!job->status.ok()) return job->status;
  if (Clock::now() >= deadline)
    return absl::DeadlineExceededError("deadline passed during the model");
  *result = std::move(job->result);
  return absl::OkStatus();
}

std::vector<std::shared_ptr<WindowBatcher::Job>> WindowBatcher::TakeBatch() {
  std::vector<std::shared_ptr<Job>> batch;
  const v2t::Engine* engine = queue_.front()->engine.get();
  int windows = 0;
  for (auto it = queue_.begin(); it != queue_.end();) {
    Job& j = **it;
    const int n = int(j.windows.size());
    if (j.engine.get() != engine || (!batch.empty() && windows + n > options_.max_batch_windows)) {
      ++it;
      continue;
    }
    windows += n;
    j.taken = true;
    batch.push_back(*it);
    it = queue_.erase(it);
    if (windows >= options_.max_batch_windows) break;
  }
  queued_windows_ -= windows;
  if (hooks_.on_queue) hooks_.on_queue(queued_windows_);
  return batch;
}

void WindowBatcher::WorkerLoop() {
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    ++idle_;
    work_cv_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
    --idle_;
    if (queue_.empty()) {
      if (stopping_) return;
      continue;
    }
    // Let a batch fill (up to max_delay after the oldest job arrived, while announced requests
    // may still add to it and it is not full), but only when no other worker is idle: with a
    // free core, running now beats running together later (one engine call uses one core).
    if (options_.max_batch_windows > 1 && idle_ == 0) {
      const auto fill_by = queue_.front()->enqueued + options_.max_delay;
      work_cv_.wait_until(lock, fill_by, [&] {
        return stopping_ || queue_.empty() || announced_ == 0 ||
               queued_windows_ >= options_.max_batch_windows;
      });
      if (queue_.empty()) continue;  // its jobs were cancelled or another worker took them
    }
    std::vector<std::shared_ptr<Job>> batch = TakeBatch();
    lock.unlock();

    const auto start = std::chrono::steady_clock::now();
    std::vector<v2t::Window> windows;
    for (const auto& j : batch) {
      std::move(j->windows.begin(), j->windows.end(), std::back_inserter(windows));
    }
    std::vector<std::vector<float>> outputs;
    const absl::Status st = batch.front()->engine->Forward(windows, &outputs);
    const auto end = std::chrono::steady_clock::now();
    if (hooks_.on_batch) hooks_.on_batch(int(windows.size()));

    lock.lock();
    size_t next = 0;
    for (const auto& j : batch) {
      const size_t n = j->windows.size();
      j->status = st;
      if (st.ok()) {
        j->result.outputs.assign(std::make_move_iterator(outputs.begin() + ptrdiff_t(next)),
                                 std::make_move_iterator(outputs.begin() + ptrdiff_t(next + n)));
      }
      next += n;
      j->result.queue_ms = MsBetween(j->enqueued, start);
      j->result.model_ms = MsBetween(start, end);
      j->done = true;
    }
    done_cv_.notify_all();
  }
}

}  // namespace vicx::server
