// `vicx-server --store DIR [--model DIR] [--flag value ...]`: the translation service.
//
// Every flag can also be set from the environment (VICX_<FLAG>, e.g. VICX_LISTEN); explicit
// flags win. SIGHUP reloads the model and store; SIGTERM/SIGINT drain (health NOT_SERVING for
// --drain-ms while still serving), then stop taking RPCs and give in-flight ones --grace-ms.
#include <csignal>
#include <cstdio>
#include <thread>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/base/file_util.h"
#include "core/base/flags.h"
#include "core/base/math_threads.h"
#include "server/vicx_server.h"

namespace vicx::server {
namespace {

int Fail(const absl::Status& st) {
  const std::string msg(st.message());
  // Flag errors already start with the command's name.
  std::fprintf(stderr, "%s%s\n",
               msg.rfind("vicx-server", 0) == 0 ? "" : "vicx-server: ", msg.c_str());
  return st.code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
}

absl::Status Positive(int64_t v, const char* flag) {
  if (v >= 1) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(flag, ": must be >= 1"));
}

int Main(int argc, char** argv) {
  // Logs go to stderr; stdout carries only the "serving on port" line that scripts wait for.
  spdlog::set_default_logger(spdlog::stderr_color_mt("vicx-server"));
  ServerOptions o;
  o.bundle.model_dir = "models/v2t-icon-cpu";
  std::string token_file, log_level = "info";
  int max_delay_us = 2000, max_request_ms = 30000, max_message_mb = 64, stream_idle_ms = 10000;
  int max_decoded_mb = 1024;
  int grace_ms = 10000, drain_ms = 0;
  FlagSet f("vicx-server",
            "Serves V2T-ICON translation (vicx.v1.Translator) over gRPC with health, reflection\n"
            "and Prometheus metrics. SIGHUP reloads model and store; SIGTERM drains and stops.");
  f.String("model", &o.bundle.model_dir, "model directory (model.json + weights)");
  f.String("store", &o.bundle.store_dir, "reference store directory (required)");
  f.String("ann-index", &o.bundle.ann_index,
           "approximate search index built from the store (vicx index ann); empty: exact search");
  f.Int("ann-ef-search", &o.bundle.ann_ef_search, "HNSW beam width of --ann-index searches");
  f.String("segmenter", &o.bundle.segmenter_dir,
           "learned arm segmenter directory (segmenter.safetensors): FULL_SCENE requests\n"
           "      without a method, and METHOD_LEARNED ones, are cut out by it; reloaded with the\n"
           "      model (empty: none)");
  f.String("listen", &o.listen, "gRPC address host:port (port 0: pick a free one)");
  f.String("metrics-listen", &o.metrics_listen, "Prometheus /metrics address (empty: off)");
  f.String("tls-cert", &o.tls_cert_file, "PEM certificate chain (TLS on when set with --tls-key)");
  f.String("tls-key", &o.tls_key_file, "PEM private key");
  f.String("auth-token-file", &token_file,
           "file of bearer tokens, one client's a line; every RPC must carry one (empty: no\n"
           "      authentication)");
  f.Int("max-frames", &o.service.frames.max_frames, "frames per request at most");
  f.Int("max-frame-side", &o.service.frames.max_side, "pixels per frame side at most");
  f.Int("frame-side", &o.service.frame_side,
        "frames with a longer side are shrunk to it as they are decoded (aspect kept)");
  f.Int("max-decoded-mb", &max_decoded_mb,
        "decoded frames held across all requests at once, MiB (more: RESOURCE_EXHAUSTED)");
  f.Int("max-batch-windows", &o.batcher.max_batch_windows,
        "model windows per engine call (1: no dynamic batching)");
  f.Int("max-delay-us", &max_delay_us, "longest wait for a model batch to fill, microseconds");
  f.Int("max-queue-windows", &o.batcher.max_queue_windows,
        "queued model windows at most (more: RESOURCE_EXHAUSTED)");
  f.Int("model-threads", &o.batcher.workers, "engine calls running at once");
  f.Int("max-in-flight", &o.service.max_in_flight,
        "RPCs served at once (more: RESOURCE_EXHAUSTED)");
  f.Int("max-in-flight-per-client", &o.service.max_in_flight_per_client,
        "RPCs one client (its token, else its address) may have in flight (0: no limit of its "
        "own)");
  f.Int("max-request-ms", &max_request_ms, "longest time any request may take in the server");
  f.Int("stream-idle-ms", &stream_idle_ms,
        "longest a TranslateStream waits for the client's next message");
  f.Int("max-message-mb", &max_message_mb, "largest request or response message, MiB");
  f.Int("search-threads", &o.service.search_threads, "store search threads per request");
  f.Int("encode-threads", &o.service.encode_threads,
        "threads decoding and encoding one request's frames (at most 64)");
  f.Int("overlap", &o.service.overlap, "frames shared by consecutive model windows");
  f.Int("grace-ms", &grace_ms, "on SIGTERM: time in-flight RPCs get to finish");
  f.Int("drain-ms", &drain_ms, "on SIGTERM: time health reports NOT_SERVING before stopping");
  f.String("log-level", &log_level, "trace, debug, info, warn, error");
  if (absl::Status st = f.Parse(argc - 1, argv + 1); !st.ok()) return Fail(st);
  if (f.help_requested()) {
    std::fputs(f.Usage().c_str(), stdout);
    return 0;
  }
  const auto level = spdlog::level::from_str(absl::AsciiStrToLower(log_level));
  if (level == spdlog::level::off && log_level != "off") {
    return Fail(absl::InvalidArgumentError("--log-level: unknown level '" + log_level + "'"));
  }
  spdlog::set_level(level);
  for (const auto& [v, name] : std::vector<std::pair<int64_t, const char*>>{
           {o.service.frames.max_frames, "--max-frames"},
           {o.service.frames.max_side, "--max-frame-side"},
           {o.batcher.max_batch_windows, "--max-batch-windows"},
           {o.batcher.max_queue_windows, "--max-queue-windows"},
           {o.batcher.workers, "--model-threads"},
           {o.service.max_in_flight, "--max-in-flight"},
           {max_request_ms, "--max-request-ms"},
           {stream_idle_ms, "--stream-idle-ms"},
           {o.service.frame_side, "--frame-side"},
           {max_decoded_mb, "--max-decoded-mb"},
           {max_message_mb, "--max-message-mb"},
           {o.service.search_threads, "--search-threads"},
           {o.service.encode_threads, "--encode-threads"},
           {o.bundle.ann_ef_search, "--ann-ef-search"}}) {
    if (absl::Status st = Positive(v, name); !st.ok()) return Fail(st);
  }
  if (o.service.encode_threads > 64) {
    return Fail(absl::InvalidArgumentError("--encode-threads: at most 64"));
  }
  if (o.service.max_in_flight_per_client < 0) {
    return Fail(absl::InvalidArgumentError("--max-in-flight-per-client: must be >= 0"));
  }
  if (max_message_mb > 1024)
    return Fail(absl::InvalidArgumentError("--max-message-mb: at most 1024"));
  if (max_delay_us < 0 || grace_ms < 0 || drain_ms < 0 || o.service.overlap < 0) {
    return Fail(
        absl::InvalidArgumentError("--max-delay-us/--grace-ms/--drain-ms/--overlap: must be >= 0"));
  }
  o.batcher.max_delay = std::chrono::microseconds(max_delay_us);
  o.service.max_request_time = std::chrono::milliseconds(max_request_ms);
  o.service.stream_idle_time = std::chrono::milliseconds(stream_idle_ms);
  o.service.max_decoded_bytes = int64_t(max_decoded_mb) << 20;
  o.max_message_bytes = max_message_mb << 20;
  if (!token_file.empty()) {
    auto token = ReadFile(token_file);
    if (!token.ok())
      return Fail(absl::InvalidArgumentError("--auth-token-file: " +
                                             std::string(token.status().message())));
    for (absl::string_view line : absl::StrSplit(*token, '\n')) {
      const absl::string_view t = absl::StripAsciiWhitespace(line);
      if (!t.empty()) o.service.auth_tokens.emplace_back(t);
    }
    if (o.service.auth_tokens.empty()) {
      return Fail(absl::InvalidArgumentError("--auth-token-file: the file holds no token"));
    }
  }

  // Parallelism is across requests: one math thread per engine call and search.
  SetMathThreads(1);
  // Signals go to the sigwait loop below, not to whichever thread happens to run.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  auto server = VicxServer::Start(o);
  if (!server.ok()) return Fail(server.status());
  if (absl::Status st = (*server)->WaitLoaded(); !st.ok()) return Fail(st);
  std::printf("vicx-server: serving on port %d (metrics port %d)\n", (*server)->port(),
              (*server)->metrics_port());
  std::fflush(stdout);

  while (true) {
    int sig = 0;
    if (sigwait(&signals, &sig) != 0) continue;
    if (sig == SIGHUP) {
      spdlog::info("SIGHUP: reloading model and store");
      (void)(*server)->Reload();  // logs its outcome; a failed reload keeps the old bundle
      continue;
    }
    spdlog::info("{}: draining for {} ms, then {} ms grace for in-flight requests",
                 sig == SIGTERM ? "SIGTERM" : "SIGINT", drain_ms, grace_ms);
    (*server)->BeginDrain();
    std::this_thread::sleep_for(std::chrono::milliseconds(drain_ms));
    (*server)->Shutdown(std::chrono::milliseconds(grace_ms));
    spdlog::info("stopped");
    return 0;
  }
}

}  // namespace
}  // namespace vicx::server

int main(int argc, char** argv) { return vicx::server::Main(argc, argv); }
