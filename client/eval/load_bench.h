// `vicx bench`: load on one or more running vicx-servers, side by side.
//
// Each concurrency level runs C client threads that send the same real video back to back for a
// fixed time; latencies are client-side (what a caller waits), errors are counted by gRPC code.
// Targets are measured one after the other at each level, so two configurations of the server
// (say, with and without dynamic batching) see the same machine conditions, and the report
// gives their throughput ratio. The in-process baseline runs the same work (PNG decode, encode,
// retrieve, model) through the translator without RPC.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/rpc/translator_client.h"
#include "core/image/image.h"

namespace vicx {

struct LoadBenchTarget {
  std::string label;
  ClientOptions client;
};

struct LoadBenchOptions {
  std::vector<LoadBenchTarget> targets;
  std::vector<Image> video;  // sent as PNG frames in every request
  vicx::v1::TranslateOptions request_options;
  std::vector<int> concurrency{1, 2, 4, 8, 16};
  double seconds_per_level = 5;
  int warmup_requests = 10;  // per target, before the first level
};

struct LoadLevel {
  std::string label;
  int concurrency = 0;
  int64_t ok = 0, errors = 0;
  std::map<std::string, int64_t> errors_by_code;
  double seconds = 0, throughput = 0;  // requests/s that succeeded
  double p50_ms = 0, p95_ms = 0, p99_ms = 0;
  double server_model_ms = 0, server_queue_ms = 0;  // medians of the server's own timings
};

absl::StatusOr<std::vector<LoadLevel>> RunLoadBench(const LoadBenchOptions& options);

struct InProcessBaseline {
  double median_ms = 0;        // decode + encode + retrieve + model
  double median_model_ms = 0;  // the engine alone
  int runs = 0;
};

// The same translation without the service: `video` encoded as PNG once (as the client sends
// it), then each run decodes it and calls Translator::Translate.
// `ann_index`: the server's --ann-index, if it uses one (empty: exact search).
absl::StatusOr<InProcessBaseline> MeasureInProcess(const std::string& model_dir,
                                                   const std::string& store_dir,
                                                   const std::string& ann_index,
                                                   const std::vector<Image>& video, int num_refs,
                                                   int runs);

// The report: one table per target, then the ratios of the first target's throughput to each
// other's, and the concurrency-1 p50 against the in-process baseline (when measured).
std::string FormatLoadBench(const std::vector<LoadLevel>& levels, const InProcessBaseline* base);

}  // namespace vicx
