#include "server/stream_workers.h"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace vicx::server {
namespace {

TEST(StreamWorkersTest, StreamsOneAfterAnotherReuseOneThread) {
  StreamWorkers workers;
  std::set<std::thread::id> ran_on;
  for (int i = 0; i < 50; ++i) {
    workers.Run([&] { ran_on.insert(std::this_thread::get_id()); }).wait();
  }
  EXPECT_EQ(ran_on.size(), 1u);
  EXPECT_EQ(workers.threads(), 1);
}

// Jobs that block until all have started: none may wait behind another, so each needs a thread.
TEST(StreamWorkersTest, JobsOpenTogetherEachGetAThreadAndThoseThreadsAreKept) {
  StreamWorkers workers;
  constexpr int kOpen = 6;
  for (int round = 0; round < 3; ++round) {
    std::mutex mu;
    std::condition_variable cv;
    int started = 0;
    std::vector<std::future<void>> done;
    for (int i = 0; i < kOpen; ++i) {
      done.push_back(workers.Run([&] {
        std::unique_lock<std::mutex> lock(mu);
        ++started;
        cv.notify_all();
        ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(10), [&] { return started == kOpen; }))
            << "a job waited behind another";
      }));
    }
    for (auto& d : done) d.wait();
    EXPECT_EQ(workers.threads(), kOpen) << "round " << round;
  }
}

TEST(StreamWorkersTest, TheFutureIsReadyOnlyOnceTheJobHasReturned) {
  StreamWorkers workers;
  std::atomic<bool> returned{false};
  std::future<void> done = workers.Run([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    returned = true;
  });
  done.wait();
  EXPECT_TRUE(returned);
}

TEST(StreamWorkersTest, DestroyingThePoolRunsWhatIsQueuedAndJoins) {
  std::atomic<int> ran{0};
  {
    StreamWorkers workers;
    for (int i = 0; i < 8; ++i) {
      workers.Run([&] {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
        ++ran;
      });
    }
  }
  EXPECT_EQ(ran, 8);
}

}  // namespace
}  // namespace vicx::server
