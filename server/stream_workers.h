// The threads that run the TranslateStream calls' work, kept from one stream to the next.
//
// A stream's work blocks (on the client's next message, on the batcher), so each open stream has
// a thread of its own. Starting one per stream would make the per-thread state of the libraries
// beneath (OpenCV's thread-local buffers, which it does not free when a thread ends) once per
// stream, a leak that grows with every stream served. Here a job goes to an idle thread, and a
// new thread starts only when none is idle, so the threads never outnumber the streams once open
// together (the admission limit bounds those).
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <future>
#include <mutex>
#include <thread>
#include <vector>

namespace vicx::server {

class StreamWorkers {
 public:
  StreamWorkers() = default;
  StreamWorkers(const StreamWorkers&) = delete;
  StreamWorkers& operator=(const StreamWorkers&) = delete;
  // Runs the jobs still queued, then joins every thread.
  ~StreamWorkers();

  // Runs `job` on an idle thread, or on a new one when none is idle (never behind another job).
  // The future is ready once `job` has returned.
  std::future<void> Run(std::function<void()> job);

  // Threads started so far.
  int threads() const;

 private:
  void Loop();

  mutable std::mutex mu_;
  std::condition_variable cv_;
  struct Job {
    std::function<void()> run;
    std::promise<void> done;
  };
  std::deque<Job> jobs_;
  int idle_ = 0;  // threads waiting for a job
  bool stop_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace vicx::server
