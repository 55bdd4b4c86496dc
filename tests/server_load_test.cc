// Load over loopback: a real vicx-server process held at its admission and queue limits by more
// client threads than it admits, for a fixed number of requests. Every request must be answered
// OK or RESOURCE_EXHAUSTED (nothing else, nothing hangs), the server must live through it, and
// its resident memory must not grow once warm (a leak per request would show in 1,200 of them).
#include <signal.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "client/eval/service_process.h"
#include "client/rpc/translator_client.h"
#include "core/base/file_util.h"
#include "core/testing/process_status.h"
#include "core/testing/test_tmp.h"
#include "proto/frame_codec.h"
#include "server/test/tiny_bundle.h"

namespace vicx {
namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;  // its quarantine holds freed memory: RSS grows
#else
constexpr bool kAddressSanitizer = false;
#endif

// vicx-server on the tiny bundle with `flags` added, without /metrics (no port to collide), its
// log in `dir`. glibc's default of up to 8 malloc arenas per core spreads 16 threads'
// allocations over many heaps that each keep their high-water mark, so RSS creeps for
// thousands of requests without a leak; two arenas (a common production setting) make RSS a
// usable leak signal.
absl::StatusOr<std::unique_ptr<ServiceProcess>> StartServer(const server::testing::TinyBundle& b,
                                                            const std::string& dir,
                                                            std::vector<std::string> flags) {
  ::setenv("MALLOC_ARENA_MAX", "2", 1);
  flags.insert(flags.begin(),
               {"--store", b.store_dir, "--model", b.model_dir, "--metrics-listen", ""});
  return ServiceProcess::Start(VICX_SERVER, flags, JoinPath(dir, "server.log"),
                               std::chrono::seconds(60));
}

TEST(ServerLoad, AtItsLimitsEveryRequestIsAnsweredAndMemoryStaysFlat) {
  const std::string dir = testing::ScratchDir();
  auto bundle = server::testing::MakeTinyBundle(JoinPath(dir, "bundle"));
  ASSERT_TRUE(bundle.ok()) << bundle.status();
  auto server =
      StartServer(*bundle, dir,
                  {"--max-in-flight", "6", "--max-queue-windows", "4", "--max-batch-windows", "4",
                   "--model-threads", "1", "--drain-ms", "0", "--grace-ms", "2000"});
  ASSERT_TRUE(server.ok()) << server.status();

  v1::TranslateVideoRequest req;
  ASSERT_TRUE(EncodeFrames(bundle->videos[0], v1::IMAGE_ENCODING_PNG, req.mutable_frames()).ok());
  ClientOptions co;
  co.address = (*server)->address();
  co.max_attempts = 1;  // each refusal is counted, not retried away
  co.deadline = std::chrono::seconds(120);

  // One channel per client thread, kept for the whole test as a long-lived caller keeps it.
  constexpr int kThreads = 16, kRounds = 8, kPerThread = 15;  // 1,920 requests
  std::vector<std::unique_ptr<TranslatorClient>> clients;
  for (int t = 0; t < kThreads; ++t) {
    auto c = TranslatorClient::Connect(co);
    ASSERT_TRUE(c.ok()) << c.status();
    clients.push_back(std::move(*c));
  }
  std::mutex mu;
  std::map<absl::StatusCode, int> codes;
  std::vector<int64_t> rss;
  for (int round = 0; round < kRounds; ++round) {
    std::vector<std::thread> threads;
    for (int t = 0; t < kThreads; ++t) {
      threads.emplace_back([&, t] {
        for (int i = 0; i < kPerThread; ++i) {
          const absl::StatusCode c = clients[size_t(t)]->TranslateVideo(req).status().code();
          std::lock_guard<std::mutex> lock(mu);
          ++codes[c];
        }
      });
    }
    for (auto& t : threads) t.join();
    rss.push_back(testing::ProcessStatusKiB((*server)->pid()));
  }
  int total = 0;
  for (const auto& [code, n] : codes) {
    total += n;
    EXPECT_TRUE(code == absl::StatusCode::kOk || code == absl::StatusCode::kResourceExhausted)
        << n << " answered " << absl::StatusCodeToString(code);
  }
  EXPECT_EQ(total, kThreads * kRounds * kPerThread);
  EXPECT_GT(codes[absl::StatusCode::kOk], 0);
  EXPECT_GT(codes[absl::StatusCode::kResourceExhausted], 0) << "the limits were never reached";
  std::printf(
      "ServerLoad: %d requests, %d OK, %d RESOURCE_EXHAUSTED; server RSS after each "
      "round (KiB):",
      total, codes[absl::StatusCode::kOk], codes[absl::StatusCode::kResourceExhausted]);
  for (int64_t r : rss) std::printf(" %lld", static_cast<long long>(r));
  std::printf("\n");

  EXPECT_EQ(::kill((*server)->pid(), 0), 0) << "the server died under load";
  auto client = TranslatorClient::Connect(co);
  ASSERT_TRUE(client.ok());
  EXPECT_TRUE((*client)->TranslateVideo(req).ok()) << "the server does not answer after the load";
  // Stopped the way Kubernetes stops it (SIGTERM); in the ASan build LeakSanitizer then checks
  // the whole process at exit and writes any leak to the server's log.
  const pid_t pid = (*server)->pid();
  server->reset();
  const std::string log = *ReadFile(JoinPath(dir, "server.log"));
  EXPECT_EQ(log.find("LeakSanitizer"), std::string::npos) << log;
  EXPECT_EQ(::kill(pid, 0), -1);  // reaped

  // Warm after four rounds (thread pools, arenas, channel buffers grown); a leak of a request's
  // decoded frames (368 KB), or of 10 KB per request, would pass 8 MiB in the 960 after that.
  ASSERT_GT(rss[3], 0);
  if (!kAddressSanitizer) {
    EXPECT_LT(rss.back() - rss[3], 8 * 1024)
        << "RSS grew from " << rss[3] << " to " << rss.back() << " KiB";
  }
}

// Small requests of large frames, at once: 6 requests of 256 black 1024 x 1024 PNGs, 3 KB each on
// the wire and 3 MiB decoded (768 MiB a request decoded whole, 4.6 GiB in all). The server
// decodes one frame at a time, keeps each shrunk to 224 px, and holds at most --max-decoded-mb
// of them across requests: every request is answered OK or RESOURCE_EXHAUSTED, the server lives,
// and its peak RSS stays within what it held before plus the budget and a margin.
TEST(ServerLoad, ABurstOfLargeFramesStaysWithinTheDecodedFramesBudget) {
  const std::string dir = testing::ScratchDir();
  auto bundle = server::testing::MakeTinyBundle(JoinPath(dir, "bundle"));
  ASSERT_TRUE(bundle.ok()) << bundle.status();
  auto server =
      StartServer(*bundle, dir, {"--max-decoded-mb", "128", "--max-request-ms", "240000"});
  ASSERT_TRUE(server.ok()) << server.status();
  ClientOptions co;
  co.address = (*server)->address();
  co.max_attempts = 1;
  co.deadline = std::chrono::seconds(240);
  v1::TranslateVideoRequest small;
  ASSERT_TRUE(EncodeFrames(bundle->videos[0], v1::IMAGE_ENCODING_PNG, small.mutable_frames()).ok());
  {
    auto c = TranslatorClient::Connect(co);
    ASSERT_TRUE(c.ok());
    ASSERT_TRUE((*c)->TranslateVideo(small).ok());  // warm
  }
  const int64_t before = testing::ProcessStatusKiB((*server)->pid(), "VmHWM:");
  ASSERT_GT(before, 0);

  v1::TranslateVideoRequest big;
  const v1::Frame black = *EncodeFrame(Image(1024, 1024, 3), v1::IMAGE_ENCODING_PNG);
  for (int i = 0; i < 256; ++i) *big.add_frames() = black;
  EXPECT_LT(big.ByteSizeLong(), 4u << 20);
  constexpr int kRequests = 6;
  std::vector<absl::StatusCode> codes(kRequests);
  std::vector<std::thread> threads;
  for (int r = 0; r < kRequests; ++r) {
    threads.emplace_back([&, r] {
      auto c = TranslatorClient::Connect(co);
      codes[size_t(r)] = c.ok() ? (*c)->TranslateVideo(big).status().code() : c.status().code();
    });
  }
  for (auto& t : threads) t.join();
  int ok = 0;
  for (absl::StatusCode c : codes) {
    EXPECT_TRUE(c == absl::StatusCode::kOk || c == absl::StatusCode::kResourceExhausted)
        << absl::StatusCodeToString(c);
    ok += c == absl::StatusCode::kOk;
  }
  EXPECT_GT(ok, 0) << "a request within the budget is served";
  const int64_t peak = testing::ProcessStatusKiB((*server)->pid(), "VmHWM:");
  std::printf("ServerLoad: %d of %d large-frame requests served; peak RSS %lld KiB (%lld before)\n",
              ok, kRequests, static_cast<long long>(peak), static_cast<long long>(before));
  EXPECT_EQ(::kill((*server)->pid(), 0), 0) << "the server died";
  auto c = TranslatorClient::Connect(co);
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE((*c)->TranslateVideo(small).ok()) << "the server does not answer after the burst";
  // The budget (128 MiB) and a margin for what decoding and translating need besides the frames
  // (one full frame per request, features, buffers); ASan's shadow memory and quarantine would
  // not fit it.
  if (!kAddressSanitizer) {
    EXPECT_LT(peak - before, 384 * 1024) << "peak RSS " << peak << " KiB, " << before << " before";
  }
}

}  // namespace
}  // namespace vicx
