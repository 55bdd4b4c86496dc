#include "client/eval/load_bench.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/ann/ann_index.h"
#include "core/base/stats.h"
#include "core/base/status_macros.h"
#include "core/data/store.h"
#include "core/translator/translator.h"
#include "core/v2t/engine.h"
#include "proto/frame_codec.h"

namespace vicx {
namespace {

namespace pb = vicx::v1;
using SteadyClock = std::chrono::steady_clock;

double Ms(SteadyClock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

absl::StatusOr<LoadLevel> RunLevel(TranslatorClient& client, const pb::TranslateVideoRequest& req,
                                   const std::string& label, int concurrency, double seconds) {
  LoadLevel lv;
  lv.label = label;
  lv.concurrency = concurrency;
  std::mutex mu;
  std::vector<double> lat, model_ms, queue_ms;
  const auto start = SteadyClock::now();
  const auto until = start + std::chrono::duration_cast<SteadyClock::duration>(
                                 std::chrono::duration<double>(seconds));
  std::vector<std::thread> threads;
  for (int t = 0; t < concurrency; ++t) {
    threads.emplace_back([&] {
      std::vector<double> my_lat, my_model, my_queue;
      std::map<std::string, int64_t> my_err;
      while (SteadyClock::now() < until) {
        const auto t0 = SteadyClock::now();
        auto ctx = client.NewContext();
        pb::TranslateVideoResponse resp;
        const grpc::Status st = client.stub()->TranslateVideo(ctx.get(), req, &resp);
        const double ms = Ms(SteadyClock::now() - t0);
        if (st.ok()) {
          my_lat.push_back(ms);
          my_model.push_back(resp.timings().model_ms());
          my_queue.push_back(resp.timings().queue_ms());
        } else {
          ++my_err[absl::StatusCodeToString(static_cast<absl::StatusCode>(st.error_code()))];
        }
      }
      std::lock_guard<std::mutex> lock(mu);
      lat.insert(lat.end(), my_lat.begin(), my_lat.end());
      model_ms.insert(model_ms.end(), my_model.begin(), my_model.end());
      queue_ms.insert(queue_ms.end(), my_queue.begin(), my_queue.end());
      for (const auto& [code, n] : my_err) {
        lv.errors_by_code[code] += n;
        lv.errors += n;
      }
    });
  }
  for (std::thread& t : threads) t.join();
  lv.seconds = Ms(SteadyClock::now() - start) / 1000.0;
  lv.ok = int64_t(lat.size());
  lv.throughput = double(lv.ok) / lv.seconds;
  lv.p50_ms = LinearQuantile(lat, 0.50);
  lv.p95_ms = LinearQuantile(lat, 0.95);
  lv.p99_ms = LinearQuantile(lat, 0.99);
  lv.server_model_ms = LinearQuantile(model_ms, 0.5);
  lv.server_queue_ms = LinearQuantile(queue_ms, 0.5);
  return lv;
}

}  // namespace

absl::StatusOr<std::vector<LoadLevel>> RunLoadBench(const LoadBenchOptions& o) {
  if (o.targets.empty()) return absl::InvalidArgumentError("--server: at least one server");
  if (o.video.empty()) return absl::InvalidArgumentError("--video: the video has no frames");
  if (!(o.seconds_per_level > 0)) return absl::InvalidArgumentError("--seconds: must be > 0");
  for (int c : o.concurrency) {
    if (c < 1 || c > 256)
      return absl::InvalidArgumentError("--concurrency: levels must be within 1..256");
  }
  pb::TranslateVideoRequest req;
  *req.mutable_options() = o.request_options;
  VICX_RETURN_IF_ERROR(EncodeFrames(o.video, pb::IMAGE_ENCODING_PNG, req.mutable_frames()));
  std::vector<std::unique_ptr<TranslatorClient>> clients;
  for (const LoadBenchTarget& t : o.targets) {
    VICX_ASSIGN_OR_RETURN(auto c, TranslatorClient::Connect(t.client));
    if (absl::Status st = c->WaitForServing(std::chrono::seconds(30)); !st.ok()) return st;
    for (int i = 0; i < o.warmup_requests; ++i) {
      auto r = c->TranslateVideo(req);
      if (!r.ok()) {
        return absl::Status(
            r.status().code(),
            absl::StrCat(t.label, ": warm-up request failed: ", r.status().message()));
      }
    }
    clients.push_back(std::move(c));
  }
  std::vector<LoadLevel> out;
  for (int c : o.concurrency) {
    for (size_t t = 0; t < o.targets.size(); ++t) {
      VICX_ASSIGN_OR_RETURN(LoadLevel lv,
                            RunLevel(*clients[t], req, o.targets[t].label, c, o.seconds_per_level));
      out.push_back(std::move(lv));
    }
  }
  return out;
}

absl::StatusOr<InProcessBaseline> MeasureInProcess(const std::string& model_dir,
                                                   const std::string& store_dir,
                                                   const std::string& ann_index,
                                                   const std::vector<Image>& video, int num_refs,
                                                   int runs) {
  if (runs < 1) return absl::InvalidArgumentError("runs: must be >= 1");
  std::vector<std::string> pngs;
  for (const Image& img : video) {
    VICX_ASSIGN_OR_RETURN(std::string png, EncodePng(img, 1));
    pngs.push_back(std::move(png));
  }
  VICX_ASSIGN_OR_RETURN(auto store, ReferenceStore::Open(store_dir));
  VICX_ASSIGN_OR_RETURN(auto engine, v2t::Engine::Load(model_dir, store->encoder_id()));
  std::unique_ptr<AnnIndex> ann;
  SearchFn search;
  if (!ann_index.empty()) {
    AnnOptions ao;
    ao.ef_search = kServingEfSearch;
    VICX_ASSIGN_OR_RETURN(ann, AnnIndex::Load(ann_index, *store, ao));
    search = ann->AsSearchFn();
  }
  VICX_ASSIGN_OR_RETURN(calib::Calibration calibration, calib::ReadCalibration(model_dir));
  VICX_ASSIGN_OR_RETURN(
      auto tr, Translator::Create(store.get(), engine.get(), std::move(calibration), search));
  TranslateOptions opts;
  opts.num_refs = num_refs;
  std::vector<double> total, model;
  for (int r = 0; r < runs; ++r) {
    const auto t0 = SteadyClock::now();
    std::vector<Image> frames;
    for (const std::string& p : pngs) {
      VICX_ASSIGN_OR_RETURN(Image img, DecodePng(p));
      frames.push_back(std::move(img));
    }
    VICX_ASSIGN_OR_RETURN(Translation t, tr->Translate(std::move(frames), opts));
    total.push_back(Ms(SteadyClock::now() - t0));
    model.push_back(t.timings.model_ms);
  }
  InProcessBaseline b;
  b.runs = runs;
  b.median_ms = LinearQuantile(total, 0.5);
  b.median_model_ms = LinearQuantile(model, 0.5);
  return b;
}

std::string FormatLoadBench(const std::vector<LoadLevel>& levels, const InProcessBaseline* base) {
  std::string out;
  std::vector<std::string> labels;
  for (const LoadLevel& l : levels) {
    if (std::find(labels.begin(), labels.end(), l.label) == labels.end()) labels.push_back(l.label);
  }
  for (const std::string& label : labels) {
    absl::StrAppendFormat(&out, "\n%s\n%6s %9s %9s %9s %9s %8s %8s %10s %10s\n", label, "conc",
                          "req/s", "p50 ms", "p95 ms", "p99 ms", "ok", "errors", "model ms",
                          "queue ms");
    for (const LoadLevel& l : levels) {
      if (l.label != label) continue;
      absl::StrAppendFormat(&out, "%6d %9.1f %9.2f %9.2f %9.2f %8d %8d %10.2f %10.2f",
                            l.concurrency, l.throughput, l.p50_ms, l.p95_ms, l.p99_ms, l.ok,
                            l.errors, l.server_model_ms, l.server_queue_ms);
      for (const auto& [code, n] : l.errors_by_code) absl::StrAppendFormat(&out, " %s=%d", code, n);
      out += "\n";
    }
  }
  if (labels.size() > 1) {
    absl::StrAppendFormat(&out, "\nthroughput ratio %s / other\n%6s", labels[0], "conc");
    for (size_t i = 1; i < labels.size(); ++i) absl::StrAppendFormat(&out, " %14s", labels[i]);
    out += "\n";
    std::map<int, std::map<std::string, double>> rps;
    for (const LoadLevel& l : levels) rps[l.concurrency][l.label] = l.throughput;
    for (const auto& [c, by] : rps) {
      absl::StrAppendFormat(&out, "%6d", c);
      for (size_t i = 1; i < labels.size(); ++i) {
        const double other = by.count(labels[i]) ? by.at(labels[i]) : 0;
        const double first = by.count(labels[0]) ? by.at(labels[0]) : 0;
        absl::StrAppendFormat(&out, " %13.2fx", other > 0 ? first / other : 0.0);
      }
      out += "\n";
    }
  }
  if (base != nullptr) {
    absl::StrAppendFormat(&out,
                          "\nin-process (same video, decode+encode+retrieve+model): median %.2f ms "
                          "(model %.2f ms) over %d runs\n",
                          base->median_ms, base->median_model_ms, base->runs);
    for (const LoadLevel& l : levels) {
      if (l.concurrency != 1) continue;
      absl::StrAppendFormat(&out, "%s concurrency 1: p50 %.2f ms = %.2fx in-process\n", l.label,
                            l.p50_ms, base->median_ms > 0 ? l.p50_ms / base->median_ms : 0.0);
    }
  }
  return out;
}

}  // namespace vicx
