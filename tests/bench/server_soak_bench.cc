// Soak benchmark (a program, not a test): a real vicx-server under mixed, hostile load for a
// fixed time, then its figures.
//
//   build/tests/server_soak_bench [--seconds 600] [--clients 24] [--max-in-flight 6]
//   [--retry-pause-ms 10]
//
// The server (vicx-server of this build, on a tiny generated model and store, or --model/--store)
// is held beyond its admission limit by --clients threads of normal calls (TranslateVideo,
// TranslateStream, RetrieveRefs of 25-frame 64 px videos; each pauses --retry-pause-ms after a
// RESOURCE_EXHAUSTED, as the README asks of callers), while another client keeps opening
// quiet streams (one message, then nothing) and a third sends bursts of small requests of large
// frames (256 black 1024 x 1024 PNGs); each has its own token, and so its share of the slots
// (--max-in-flight-per-client). It reports, per kind of call, how each was
// answered and the p50/p95/p99 latency of the answers, against the same normal calls made alone
// before the load; the server's RSS over time; and the checks: no crash, every call answered
// OK, RESOURCE_EXHAUSTED or DEADLINE_EXCEEDED within the cap (plus 2 s), RSS growth under 5%
// (the least RSS in the last fifth of the run against that in the second, after the warm-up), the
// normal calls' loaded p50 within 1.5x of alone (of the calls that were served).
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <climits>
#include <cstdio>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "client/eval/service_process.h"
#include "client/rpc/translator_client.h"
#include "core/base/file_util.h"
#include "core/base/flags.h"
#include "core/base/stats.h"
#include "core/testing/process_status.h"
#include "proto/frame_codec.h"
#include "server/test/tiny_bundle.h"

namespace vicx {
namespace {

namespace pb = vicx::v1;
using Steady = std::chrono::steady_clock;

double Ms(Steady::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

// Answers of one kind of call: codes and latencies (ms) of each.
struct Tally {
  std::map<grpc::StatusCode, int> codes;
  std::vector<double> ok_ms, all_ms;
  double worst_ms = 0;
  void Add(grpc::StatusCode code, double ms) {
    ++codes[code];
    all_ms.push_back(ms);
    if (code == grpc::StatusCode::OK) ok_ms.push_back(ms);
    worst_ms = std::max(worst_ms, ms);
  }
};

class Soak {
 public:
  Soak(std::string address, int seconds, int clients, int cap_ms, int quiet, int burst,
       int retry_pause_ms)
      : address_(std::move(address)),
        seconds_(seconds),
        clients_(clients),
        cap_ms_(cap_ms),
        quiet_(quiet),
        burst_(burst),
        retry_pause_ms_(retry_pause_ms) {}

  // Three clients: the normal calls, the quiet streams, the large-frame bursts.
  static constexpr char kNormal[] = "normal-client-token", kQuiet[] = "quiet-client-token",
                        kBulk[] = "bulk-client-token";

  int Run(const std::vector<Image>& video, pid_t server_pid);
  // The two attacks alone: `quiet` quiet streams and then a TranslateVideo from another client;
  // `large` concurrent requests of 512 black 1024 x 1024 PNGs.
  int Attacks(const std::vector<Image>& video, pid_t server_pid, int quiet, int large);

 private:
  std::unique_ptr<TranslatorClient> Connect(const char* token) const {
    ClientOptions co;
    co.address = address_;
    co.auth_token = token;
    co.max_attempts = 1;
    co.deadline = std::chrono::seconds(120);
    auto c = TranslatorClient::Connect(co);
    return c.ok() ? std::move(*c) : nullptr;
  }
  grpc::StatusCode Video(TranslatorClient& c) const {
    return grpc::StatusCode(c.TranslateVideo(video_req_).status().code());
  }
  grpc::StatusCode Refs(TranslatorClient& c) const {
    return grpc::StatusCode(c.RetrieveRefs(refs_req_).status().code());
  }
  grpc::StatusCode Stream(TranslatorClient& c) const {
    auto ctx = c.NewContext();
    auto stream = c.stub()->TranslateStream(ctx.get());
    for (int i = 0; i < video_req_.frames_size(); i += 5) {
      pb::TranslateStreamRequest msg;
      for (int j = i; j < std::min(video_req_.frames_size(), i + 5); ++j) {
        *msg.add_frames() = video_req_.frames(j);
      }
      if (!stream->Write(msg)) break;
    }
    stream->WritesDone();
    pb::TranslateStreamResponse resp;
    while (stream->Read(&resp)) {
    }
    return stream->Finish().error_code();
  }
  void Record(const std::string& kind, grpc::StatusCode code, Steady::time_point t0) {
    const double ms = Ms(Steady::now() - t0);
    {
      std::lock_guard<std::mutex> lock(mu_);
      tallies_[kind].Add(code, ms);
    }
    // A refused client retries after a pause, as any client should; spinning would spend the
    // 2 cores the server and the load share on refusals.
    if (code == grpc::StatusCode::RESOURCE_EXHAUSTED) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }

  const std::string address_;
  const int seconds_, clients_, cap_ms_;
  const int quiet_, burst_;   // quiet streams open at a time; large-frame requests per burst
  const int retry_pause_ms_;  // a normal client's mean pause after RESOURCE_EXHAUSTED
  pb::TranslateVideoRequest video_req_, big_req_;
  pb::RetrieveRefsRequest refs_req_;
  std::mutex mu_;
  std::map<std::string, Tally> tallies_;
};

int Soak::Run(const std::vector<Image>& video, pid_t server_pid) {
  for (const Image& f : video) *video_req_.add_frames() = *EncodeFrame(f, pb::IMAGE_ENCODING_PNG);
  *refs_req_.mutable_frames() = video_req_.frames();
  const pb::Frame black = *EncodeFrame(Image(1024, 1024, 3), pb::IMAGE_ENCODING_PNG);
  for (int i = 0; i < 256; ++i) *big_req_.add_frames() = black;

  // Alone: the normal calls one at a time, for the unloaded p50.
  std::map<std::string, std::vector<double>> alone;
  {
    auto c = Connect(kNormal);
    for (int i = 0; i < 40; ++i) {
      for (const char* kind : {"TranslateVideo", "TranslateStream", "RetrieveRefs"}) {
        const auto t0 = Steady::now();
        const grpc::StatusCode code = std::string(kind) == "TranslateVideo"    ? Video(*c)
                                      : std::string(kind) == "TranslateStream" ? Stream(*c)
                                                                               : Refs(*c);
        if (code == grpc::StatusCode::OK) alone[kind].push_back(Ms(Steady::now() - t0));
      }
    }
  }

  const auto end = Steady::now() + std::chrono::seconds(seconds_);
  std::atomic<bool> stop{false};
  std::vector<std::thread> threads;
  for (int t = 0; t < clients_; ++t) {
    threads.emplace_back([&, t] {
      auto c = Connect(kNormal);
      std::mt19937 rng{uint32_t(t)};
      for (int i = t; !stop; ++i) {
        const auto t0 = Steady::now();
        const char* kind = i % 3 == 0   ? "TranslateVideo"
                           : i % 3 == 1 ? "TranslateStream"
                                        : "RetrieveRefs";
        const grpc::StatusCode code = i % 3 == 0 ? Video(*c) : i % 3 == 1 ? Stream(*c) : Refs(*c);
        Record(kind, code, t0);
        // As the README asks of callers: after RESOURCE_EXHAUSTED, a pause (jittered) first.
        if (code == grpc::StatusCode::RESOURCE_EXHAUSTED && retry_pause_ms_ > 0) {
          std::uniform_int_distribution<int> pause(retry_pause_ms_ / 2, retry_pause_ms_ * 3 / 2);
          std::this_thread::sleep_for(std::chrono::milliseconds(pause(rng)));
        }
      }
    });
  }
  threads.emplace_back([&] {  // quiet streams, quiet_ at a time
    auto c = Connect(kQuiet);
    while (!stop && quiet_ > 0) {
      std::vector<std::thread> quiet;
      for (int q = 0; q < quiet_; ++q) {
        quiet.emplace_back([&] {
          const auto t0 = Steady::now();
          auto ctx = c->NewContext();
          ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(300));
          auto stream = c->stub()->TranslateStream(ctx.get());
          pb::TranslateStreamRequest msg;
          *msg.add_frames() = video_req_.frames(0);
          stream->Write(msg);
          pb::TranslateStreamResponse resp;
          while (stream->Read(&resp)) {
          }
          Record("quiet TranslateStream", stream->Finish().error_code(), t0);
        });
      }
      for (auto& q : quiet) q.join();
    }
  });
  threads.emplace_back([&] {  // bursts of burst_ small requests of large frames, every 20 s
    auto c = Connect(kBulk);
    while (!stop && burst_ > 0) {
      std::vector<std::thread> burst;
      for (int b = 0; b < burst_; ++b) {
        burst.emplace_back([&] {
          const auto t0 = Steady::now();
          Record("large-frame TranslateVideo",
                 grpc::StatusCode(c->TranslateVideo(big_req_).status().code()), t0);
        });
      }
      for (auto& b : burst) b.join();
      for (int s = 0; s < 200 && !stop; ++s)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  std::vector<std::pair<double, int64_t>> rss;  // (seconds, KiB)
  const auto start = Steady::now();
  while (Steady::now() < end) {
    std::this_thread::sleep_for(std::chrono::seconds(5));
    rss.push_back({std::chrono::duration<double>(Steady::now() - start).count(),
                   testing::ProcessStatusKiB(server_pid, "VmRSS:")});
  }
  stop = true;
  for (auto& t : threads) t.join();
  const bool alive = ::kill(server_pid, 0) == 0;

  std::printf("server_soak_bench: %d s, %d client threads + quiet streams + large-frame bursts\n\n",
              seconds_, clients_);
  std::printf(
      "| call | answered | OK | RESOURCE_EXHAUSTED | DEADLINE_EXCEEDED | other | p50 ms "
      "(OK) | p95 | p99 | worst ms | p50 alone |\n|---|---|---|---|---|---|---|---|---|---|"
      "---|\n");
  bool in_cap = true, codes_ok = true, p50_ok = true;
  for (auto& [kind, t] : tallies_) {
    int other = 0, n = 0;
    for (const auto& [code, k] : t.codes) {
      n += k;
      if (code != grpc::StatusCode::OK && code != grpc::StatusCode::RESOURCE_EXHAUSTED &&
          code != grpc::StatusCode::DEADLINE_EXCEEDED) {
        other += k;
      }
    }
    codes_ok &= other == 0;
    in_cap &= t.worst_ms <= cap_ms_ + 2000;
    std::sort(t.ok_ms.begin(), t.ok_ms.end());
    const double p50 = t.ok_ms.empty() ? 0 : SortedLinearQuantile(t.ok_ms, 0.5);
    std::string alone_p50 = "-";
    if (alone.count(kind) && !alone[kind].empty()) {
      std::sort(alone[kind].begin(), alone[kind].end());
      const double a = SortedLinearQuantile(alone[kind], 0.5);
      alone_p50 = absl::StrCat(a);
      p50_ok &= p50 <= 1.5 * a;
    }
    std::printf("| %s | %d | %d | %d | %d | %d | %.1f | %.1f | %.1f | %.0f | %s |\n", kind.c_str(),
                n, t.codes[grpc::StatusCode::OK], t.codes[grpc::StatusCode::RESOURCE_EXHAUSTED],
                t.codes[grpc::StatusCode::DEADLINE_EXCEEDED], other, p50,
                t.ok_ms.empty() ? 0 : SortedLinearQuantile(t.ok_ms, 0.95),
                t.ok_ms.empty() ? 0 : SortedLinearQuantile(t.ok_ms, 0.99), t.worst_ms,
                alone_p50.c_str());
  }
  // Growth is measured on the floor, the least RSS over a fifth of the run: the RSS the server
  // comes back to between bursts. A single sample says only whether a burst was under way.
  const size_t fifth = rss.size() / 5;
  auto floor_kib = [&](size_t from, size_t to) {
    int64_t m = INT64_MAX;
    for (size_t i = from; i < to && i < rss.size(); ++i) m = std::min(m, rss[i].second);
    return m == INT64_MAX ? int64_t(0) : m;
  };
  const int64_t floor_early = floor_kib(fifth, 2 * fifth),
                floor_late = floor_kib(4 * fifth, rss.size());
  const int64_t last = rss.empty() ? 0 : rss.back().second;
  int64_t peak = 0;
  for (const auto& [_, kib] : rss) peak = std::max(peak, kib);
  const double growth =
      floor_early > 0 ? double(floor_late - floor_early) / double(floor_early) : 0;
  std::printf("\nserver RSS (MiB) every 5 s:");
  for (const auto& [s, kib] : rss) std::printf(" %.0f", kib / 1024.0);
  std::printf(
      "\nRSS floor after warm-up (the 2nd fifth of the run) %.1f MiB, in the last fifth %.1f MiB "
      "(%+.1f%%); at the end %.1f MiB, peak %.1f MiB\n",
      floor_early / 1024.0, floor_late / 1024.0, 100 * growth, last / 1024.0, peak / 1024.0);
  const bool rss_ok = growth < 0.05;
  std::printf(
      "\nchecks: server alive %s; every answer OK/RESOURCE_EXHAUSTED/DEADLINE_EXCEEDED %s; "
      "every call within the cap + 2 s %s; RSS growth < 5%% %s; loaded p50 <= 1.5x alone %s\n",
      alive ? "yes" : "NO", codes_ok ? "yes" : "NO", in_cap ? "yes" : "NO", rss_ok ? "yes" : "NO",
      p50_ok ? "yes" : "NO");
  return alive && codes_ok && in_cap && rss_ok ? 0 : 1;
}

int Soak::Attacks(const std::vector<Image>& video, pid_t server_pid, int quiet, int large) {
  for (const Image& f : video) *video_req_.add_frames() = *EncodeFrame(f, pb::IMAGE_ENCODING_PNG);
  // 1. Quiet streams hold what they are admitted to; another client's TranslateVideo meanwhile.
  auto qc = Connect(kQuiet);
  std::vector<std::unique_ptr<grpc::ClientContext>> ctxs;
  std::vector<std::unique_ptr<
      grpc::ClientReaderWriter<pb::TranslateStreamRequest, pb::TranslateStreamResponse>>>
      streams;
  const auto t0 = Steady::now();
  for (int i = 0; i < quiet; ++i) {
    ctxs.push_back(qc->NewContext());
    ctxs.back()->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(300));
    streams.push_back(qc->stub()->TranslateStream(ctxs.back().get()));
    pb::TranslateStreamRequest msg;
    *msg.add_frames() = video_req_.frames(0);
    streams.back()->Write(msg);
  }
  std::this_thread::sleep_for(std::chrono::seconds(1));
  auto nc = Connect(kNormal);
  const auto t1 = Steady::now();
  absl::Status first = nc->TranslateVideo(video_req_).status();
  int refused = 0;
  while (!first.ok() && Steady::now() - t1 < std::chrono::seconds(120)) {
    ++refused;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    first = nc->TranslateVideo(video_req_).status();
  }
  std::printf(
      "quiet streams: %d opened; another client's TranslateVideo %s after %.2f s (%d "
      "refusals before)\n",
      quiet, first.ok() ? "served" : "NOT served", Ms(Steady::now() - t1) / 1000, refused);
  std::map<grpc::StatusCode, int> codes;
  double last_end = 0;
  for (auto& st : streams) {
    pb::TranslateStreamResponse resp;
    while (st->Read(&resp)) {
    }
    ++codes[st->Finish().error_code()];
    last_end = std::max(last_end, Ms(Steady::now() - t0) / 1000);
  }
  std::printf("quiet streams ended:");
  for (const auto& [code, n] : codes) std::printf(" %d with code %d", n, int(code));
  std::printf(" (the last after %.1f s)\n", last_end);

  // 2. Small requests of large frames, all at once.
  pb::TranslateVideoRequest big;
  const pb::Frame black = *EncodeFrame(Image(1024, 1024, 3), pb::IMAGE_ENCODING_PNG);
  for (int i = 0; i < 512; ++i) *big.add_frames() = black;
  const int64_t before = testing::ProcessStatusKiB(server_pid, "VmHWM:");
  std::vector<grpc::StatusCode> big_codes(static_cast<size_t>(large));
  std::vector<std::thread> threads;
  const auto t2 = Steady::now();
  for (int i = 0; i < large; ++i) {
    threads.emplace_back([&, i] {
      auto c = Connect(kBulk);
      big_codes[size_t(i)] = grpc::StatusCode(c->TranslateVideo(big).status().code());
    });
  }
  for (auto& t : threads) t.join();
  std::map<grpc::StatusCode, int> bc;
  for (grpc::StatusCode c : big_codes) ++bc[c];
  const bool alive = ::kill(server_pid, 0) == 0 && nc->TranslateVideo(video_req_).ok();
  std::printf("large frames: %d requests of 512 frames (%.1f MB on the wire each) in %.1f s:",
              large, big.ByteSizeLong() / 1e6, Ms(Steady::now() - t2) / 1000);
  for (const auto& [code, n] : bc) std::printf(" %d with code %d", n, int(code));
  std::printf("; peak RSS %.0f MiB (%.0f before); server alive and answering: %s\n",
              testing::ProcessStatusKiB(server_pid, "VmHWM:") / 1024.0, before / 1024.0,
              alive ? "yes" : "NO");
  return first.ok() && alive ? 0 : 1;
}

}  // namespace
}  // namespace vicx

int main(int argc, char** argv) {
  using namespace vicx;
  int64_t seconds = 600, clients = 24, max_in_flight = 6, per_client = 2, cap_ms = 30000,
          idle_ms = 10000;
  int64_t attack_quiet = 0, attack_large = 14, quiet = 8, burst = 4, retry_pause = 10;
  std::string model, store, server_bin = VICX_SERVER, work = "/tmp/vicx-soak";
  FlagSet f("server_soak_bench",
            "A real vicx-server under mixed, hostile load for a fixed time (see the file's top).");
  f.Int("seconds", &seconds, "how long the load runs");
  f.Int("clients", &clients, "threads of normal calls (each one call at a time)");
  f.Int("max-in-flight", &max_in_flight, "the server's --max-in-flight");
  f.Int("max-in-flight-per-client", &per_client, "the server's --max-in-flight-per-client");
  f.Int("max-request-ms", &cap_ms, "the server's --max-request-ms");
  f.Int("stream-idle-ms", &idle_ms, "the server's --stream-idle-ms");
  f.String("model", &model, "model directory (default: a tiny generated one)");
  f.String("store", &store, "reference store (default: a tiny generated one)");
  f.String("server", &server_bin, "the vicx-server binary (e.g. a wrapper that profiles it)");
  f.String("work", &work, "scratch directory (the tiny bundle, the server's log)");
  f.Int("quiet-streams", &quiet, "quiet streams the soak keeps open at a time (0: none)");
  f.Int("burst", &burst, "large-frame requests per burst, a burst every 20 s (0: none)");
  f.Int("retry-pause-ms", &retry_pause,
        "a normal client's mean pause after RESOURCE_EXHAUSTED (jittered 0.5x-1.5x; 0: none)");
  f.Int("attack-quiet-streams", &attack_quiet,
        "instead of the soak: this many quiet streams, then another client's TranslateVideo, then "
        "--attack-large-requests requests of 512 large frames at once");
  f.Int("attack-large-requests", &attack_large, "see --attack-quiet-streams");
  if (absl::Status st = f.Parse(argc - 1, argv + 1); !st.ok()) {
    std::fprintf(stderr, "%s\n", std::string(st.message()).c_str());
    return 2;
  }
  if (f.help_requested()) {
    std::fputs(f.Usage().c_str(), stdout);
    return 0;
  }
  if (seconds < 10 || clients < 1 || max_in_flight < 1 || cap_ms < 1000 || idle_ms < 1 ||
      quiet < 0 || burst < 0 || retry_pause < 0) {
    std::fprintf(stderr,
                 "server_soak_bench: --seconds >= 10, --clients and --max-in-flight >= 1, "
                 "--max-request-ms >= 1000, --stream-idle-ms >= 1, --quiet-streams, --burst and "
                 "--retry-pause-ms >= 0\n");
    return 2;
  }
  if (!RemoveAll(JoinPath(work, "bundle")).ok() || !MakeDirs(work).ok()) return 1;
  std::vector<Image> video;
  auto bundle = server::testing::MakeTinyBundle(JoinPath(work, "bundle"));
  if (!bundle.ok()) {
    std::fprintf(stderr, "%s\n", std::string(bundle.status().message()).c_str());
    return 1;
  }
  if (model.empty() != store.empty()) {
    std::fprintf(stderr, "server_soak_bench: give both --model and --store, or neither\n");
    return 2;
  }
  if (model.empty()) {
    model = bundle->model_dir;
    store = bundle->store_dir;
  }
  for (int i = 0; i < 25; ++i) video.push_back(bundle->videos[size_t(i % 6)][size_t(i)]);
  const std::string tokens = JoinPath(work, "tokens");
  if (!WriteFileAtomic(tokens,
                       absl::StrCat(Soak::kNormal, "\n", Soak::kQuiet, "\n", Soak::kBulk, "\n"))
           .ok()) {
    return 1;
  }
  ::setenv("MALLOC_ARENA_MAX", "2", 1);
  auto server = ServiceProcess::Start(
      server_bin,
      {"--store", store, "--model", model, "--auth-token-file", tokens, "--max-in-flight",
       absl::StrCat(max_in_flight), "--max-in-flight-per-client", absl::StrCat(per_client),
       "--max-request-ms", absl::StrCat(cap_ms), "--stream-idle-ms", absl::StrCat(idle_ms),
       "--metrics-listen", "", "--log-level", "warn"},
      JoinPath(work, "server.log"), std::chrono::seconds(120));
  if (!server.ok()) {
    std::fprintf(stderr, "%s\n", std::string(server.status().message()).c_str());
    return 1;
  }
  Soak soak((*server)->address(), int(seconds), int(clients), int(cap_ms), int(quiet), int(burst),
            int(retry_pause));
  if (attack_quiet > 0) {
    return soak.Attacks(video, (*server)->pid(), int(attack_quiet), int(attack_large));
  }
  return soak.Run(video, (*server)->pid());
}
