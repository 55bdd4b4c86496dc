#include "server/stream_workers.h"

#include <utility>

namespace vicx::server {

StreamWorkers::~StreamWorkers() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  for (std::thread& t : threads_) t.join();
}

std::future<void> StreamWorkers::Run(std::function<void()> job) {
  Job queued{std::move(job), {}};
  std::future<void> done = queued.done.get_future();
  std::lock_guard<std::mutex> lock(mu_);
  jobs_.push_back(std::move(queued));
  // A thread counts as idle until it has taken a job, so each queued job needs an idle thread.
  if (int(jobs_.size()) > idle_) {
    threads_.emplace_back([this] { Loop(); });
  } else {
    cv_.notify_one();
  }
  return done;
}

int StreamWorkers::threads() const {
  std::lock_guard<std::mutex> lock(mu_);
  return int(threads_.size());
}

void StreamWorkers::Loop() {
  std::unique_lock<std::mutex> lock(mu_);
  ++idle_;
  while (true) {
    cv_.wait(lock, [this] { return stop_ || !jobs_.empty(); });
    if (jobs_.empty()) return;  // stopping, and nothing left to run
    Job job = std::move(jobs_.front());
    jobs_.pop_front();
    --idle_;
    lock.unlock();
    job.run();
    lock.lock();
    // Idle again before the caller learns the job is done, so that its next job finds this thread.
    ++idle_;
    job.done.set_value();
  }
}

}  // namespace vicx::server
