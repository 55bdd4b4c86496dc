#include "server/window_batcher.h"

#include <gtest/gtest.h>

#include <mutex>
#include <random>
#include <thread>

#include "core/testing/test_tmp.h"
#include "server/test/tiny_bundle.h"

namespace vicx::server {
namespace {

using Clock = WindowBatcher::Clock;

class WindowBatcherTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto b = testing::MakeTinyBundle(vicx::testing::ScratchDir());
    ASSERT_TRUE(b.ok()) << b.status();
    auto e = v2t::Engine::Load(b->model_dir);
    ASSERT_TRUE(e.ok()) << e.status();
    engine_ = std::move(*e);
    auto e2 = v2t::Engine::Load(b->model_dir);
    ASSERT_TRUE(e2.ok()) << e2.status();
    other_engine_ = std::move(*e2);
  }

  // A window of `frames` random query frames without references.
  v2t::Window RandomWindow(int frames, uint32_t seed) const {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.f, 1.f);
    v2t::Window w;
    w.frames = frames;
    w.slots = 0;
    w.query.resize(size_t(frames) * engine_->meta().arch.image_dim);
    for (float& v : w.query) v = u(rng);
    w.num_valid.assign(size_t(frames), 0);
    return w;
  }

  std::vector<float> Direct(const v2t::Window& w) const {
    std::vector<std::vector<float>> out;
    EXPECT_TRUE(engine_->Forward({w}, &out).ok());
    return out.at(0);
  }

  static Clock::time_point Far() { return Clock::now() + std::chrono::seconds(60); }
  static std::function<bool()> Never() {
    return [] { return false; };
  }

  std::shared_ptr<const v2t::Engine> engine_, other_engine_;
};

// The windows of every engine call the batcher makes.
class BatchSizes {
 public:
  BatcherHooks Hooks() {
    return {[this](int n) {
              std::lock_guard<std::mutex> l(mu_);
              sizes_.push_back(n);
            },
            nullptr};
  }
  std::vector<int> Get() {
    std::lock_guard<std::mutex> l(mu_);
    return sizes_;
  }

 private:
  std::mutex mu_;
  std::vector<int> sizes_;
};

void ExpectNear(const std::vector<float>& a, const std::vector<float>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], 1e-5) << i;
}

TEST_F(WindowBatcherTest, ALoneRequestRunsAtOnceAndMatchesTheEngine) {
  BatcherOptions o;
  o.max_delay = std::chrono::seconds(30);  // would be seen if a lone request waited for a batch
  WindowBatcher b(o);
  const v2t::Window w = RandomWindow(25, 1);
  BatchResult r;
  auto announced = b.Announce();
  ASSERT_TRUE(b.Run(engine_, {w}, Far(), Never(), &r, &announced).ok());
  ASSERT_EQ(r.outputs.size(), 1u);
  ExpectNear(r.outputs[0], Direct(w));
  EXPECT_LT(r.queue_ms, 10000);
}

TEST_F(WindowBatcherTest, ConcurrentRequestsShareOneEngineCall) {
  BatcherOptions o;
  o.workers = 1;
  o.max_batch_windows = 8;
  o.max_delay = std::chrono::seconds(30);
  BatchSizes sizes;
  WindowBatcher b(o, sizes.Hooks());
  constexpr int kRequests = 4;
  std::vector<WindowBatcher::Announcement> coming;
  for (int i = 0; i < kRequests; ++i) coming.push_back(b.Announce());
  std::vector<BatchResult> results(kRequests);
  std::vector<absl::Status> status(kRequests);
  std::vector<v2t::Window> windows;
  for (int i = 0; i < kRequests; ++i) windows.push_back(RandomWindow(10 + 5 * i, 10 + i));
  std::vector<std::thread> threads;
  for (int i = 0; i < kRequests; ++i) {
    threads.emplace_back([&, i] {
      status[i] = b.Run(engine_, {windows[i]}, Far(), Never(), &results[i], &coming[i]);
    });
  }
  for (auto& t : threads) t.join();
  for (int i = 0; i < kRequests; ++i) {
    ASSERT_TRUE(status[i].ok()) << status[i];
    ExpectNear(results[i].outputs.at(0), Direct(windows[i]));
  }
  EXPECT_EQ(sizes.Get(), std::vector<int>{kRequests});
}

TEST_F(WindowBatcherTest, EnginesNeverShareACall) {
  BatcherOptions o;
  o.workers = 1;
  o.max_delay = std::chrono::seconds(30);
  BatchSizes sizes;
  WindowBatcher b(o, sizes.Hooks());
  std::vector<WindowBatcher::Announcement> coming;
  for (int i = 0; i < 4; ++i) coming.push_back(b.Announce());
  std::vector<std::thread> threads;
  std::vector<absl::Status> status(4);
  for (int i = 0; i < 4; ++i) {
    threads.emplace_back([&, i] {
      BatchResult r;
      status[i] = b.Run(i % 2 ? other_engine_ : engine_, {RandomWindow(25, i)}, Far(), Never(), &r,
                        &coming[i]);
    });
  }
  for (auto& t : threads) t.join();
  for (const auto& s : status) EXPECT_TRUE(s.ok()) << s;
  std::vector<int> batches = sizes.Get();
  std::sort(batches.begin(), batches.end());
  EXPECT_EQ(batches, (std::vector<int>{2, 2}));
}

// With one worker waiting for an announced request that never comes, a queued job stays queued
// for max_delay: long enough to meet its deadline, its caller leaving, or a full queue.
class HeldBatcher {
 public:
  explicit HeldBatcher(int max_queue_windows) {
    BatcherOptions o;
    o.workers = 1;
    o.max_batch_windows = 8;
    o.max_queue_windows = max_queue_windows;
    o.max_delay = std::chrono::seconds(30);
    batcher = std::make_unique<WindowBatcher>(o);
    hold = batcher->Announce();
  }
  std::unique_ptr<WindowBatcher> batcher;
  WindowBatcher::Announcement hold;
};

TEST_F(WindowBatcherTest, DeadlineWhileQueuedDropsTheJob) {
  HeldBatcher h(8);
  BatchResult r;
  const absl::Status st = h.batcher->Run(engine_, {RandomWindow(25, 3)},
                                         Clock::now() + std::chrono::milliseconds(50), Never(), &r);
  EXPECT_EQ(st.code(), absl::StatusCode::kDeadlineExceeded) << st;
  EXPECT_EQ(h.batcher->queued_windows(), 0);
}

TEST_F(WindowBatcherTest, CallerGoneWhileQueuedDropsTheJob) {
  HeldBatcher h(8);
  const auto start = std::chrono::steady_clock::now();
  auto cancelled = [&] {
    return std::chrono::steady_clock::now() - start > std::chrono::milliseconds(50);
  };
  BatchResult r;
  const absl::Status st = h.batcher->Run(engine_, {RandomWindow(25, 3)}, Far(), cancelled, &r);
  EXPECT_EQ(st.code(), absl::StatusCode::kCancelled) << st;
  EXPECT_EQ(h.batcher->queued_windows(), 0);
}

TEST_F(WindowBatcherTest, ExpiredOrCancelledBeforeQueueingNeverQueues) {
  WindowBatcher b(BatcherOptions{});
  BatchResult r;
  EXPECT_EQ(
      b.Run(engine_, {RandomWindow(5, 1)}, Clock::now() - std::chrono::seconds(1), Never(), &r)
          .code(),
      absl::StatusCode::kDeadlineExceeded);
  EXPECT_EQ(b.Run(
                 engine_, {RandomWindow(5, 1)}, Far(), [] { return true; }, &r)
                .code(),
            absl::StatusCode::kCancelled);
}

TEST_F(WindowBatcherTest, FullQueueIsResourceExhausted) {
  HeldBatcher h(8);
  absl::Status first;
  std::thread t([&] {
    BatchResult r;
    std::vector<v2t::Window> six;
    for (int i = 0; i < 6; ++i) six.push_back(RandomWindow(5, i));
    first = h.batcher->Run(engine_, six, Far(), Never(), &r);
  });
  while (h.batcher->queued_windows() < 6) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  BatchResult r;
  std::vector<v2t::Window> three(3, RandomWindow(5, 9));
  const absl::Status st = h.batcher->Run(engine_, three, Far(), Never(), &r);
  EXPECT_EQ(st.code(), absl::StatusCode::kResourceExhausted) << st;
  EXPECT_NE(std::string(st.message()).find("queue is full"), std::string::npos) << st;
  h.hold.Release();  // the worker stops waiting and runs the queued six
  t.join();
  EXPECT_TRUE(first.ok()) << first;
}

TEST_F(WindowBatcherTest, EngineErrorsReachTheCaller) {
  WindowBatcher b(BatcherOptions{});
  v2t::Window bad = RandomWindow(25, 1);
  bad.query.pop_back();
  BatchResult r;
  EXPECT_EQ(b.Run(engine_, {bad}, Far(), Never(), &r).code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vicx::server
