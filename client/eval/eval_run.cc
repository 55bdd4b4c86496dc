#include "client/eval/eval_run.h"

#include <chrono>
#include <map>
#include <memory>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "client/eval/eval_report.h"
#include "client/eval/run_log.h"
#include "client/eval/run_video.h"
#include "client/eval/service_process.h"
#include "client/loop/closed_loop.h"
#include "client/loop/oracle_planner.h"
#include "client/rpc/grpc_planner.h"
#include "client/rpc/http_planner.h"
#include "client/rpc/translator_client.h"
#include "client/tools/cli.h"
#include "core/base/file_util.h"
#include "core/base/forked_workers.h"
#include "core/base/math_threads.h"
#include "core/base/progress.h"
#include "core/base/sha256.h"
#include "core/base/status_macros.h"
#include "core/data/store.h"
#include "core/translator/translator.h"
#include "core/v2t/engine.h"
#include "sim/expert_rollout.h"

namespace vicx {
namespace {

using nlohmann::json;

// Attempts per call to vicx-server and to a gRPC planner (backoff capped at 2 s: ~1 minute).
constexpr int kEndpointAttempts = 30;

json ProfileJson(const DegradationProfile& p) {
  return {{"name", p.name},
          {"plan_error_prob", p.target_error_prob},
          {"plan_error_m", {p.target_error_min_m, p.target_error_max_m}},
          {"plan_error_ramp_steps", p.target_error_ramp_steps},
          {"speed", {p.speed_min, p.speed_max}},
          {"blur_sigma", p.blur_sigma_max_px},
          {"noise_sigma", p.noise_sigma},
          {"color_gain", p.color_gain},
          {"brightness", p.brightness},
          {"jitter_px", p.jitter_px}};
}

bool NeedsTranslation(const EvalGrid& g) {
  for (TranslatorKind k : g.translators) {
    if (k != TranslatorKind::kTrue) return true;
  }
  return false;
}

// What each worker connects to (resolved in the parent, which starts any local services).
struct Endpoints {
  std::string translator;  // host:port, or empty (in process, or no learned translator)
  std::string planner;     // "oracle", grpc://..., http://...
  // Started here, on loopback: frames to and from them travel raw, not as PNG.
  bool local_translator = false, local_planner = false;
};

// A worker's translation backend.
struct Backend {
  LoadedTranslator local;
  std::unique_ptr<TranslatorClient> remote;
  std::unique_ptr<ArmSegmenter> segmenter;  // in process, for learned full-scene segmentation
  std::string model_id, store_id, segmenter_id;
  double segmenter_threshold = 0;
};

bool SegmentsLearned(const EvalOptions& o) {
  return o.full_scene && o.segment == SegmentMethod::kLearned;
}

absl::StatusOr<std::unique_ptr<Backend>> MakeBackend(const EvalOptions& o, const Endpoints& ep) {
  auto b = std::make_unique<Backend>();
  if (!NeedsTranslation(o.grid)) return b;
  if (!ep.translator.empty()) {
    ClientOptions co;
    co.address = ep.translator;
    co.deadline = std::chrono::milliseconds(120000);
    // An evaluation outlives a server restart: UNAVAILABLE (down, or loading again) is retried
    // for about a minute before the run, and the evaluation, fail (it then resumes).
    co.max_attempts = kEndpointAttempts;
    co.max_backoff = std::chrono::milliseconds(2000);
    co.retry_server_cancelled = true;  // translation is idempotent
    VICX_ASSIGN_OR_RETURN(b->remote, TranslatorClient::Connect(co));
    VICX_RETURN_IF_ERROR(b->remote->WaitForServing(std::chrono::seconds(300)));
    VICX_ASSIGN_OR_RETURN(vicx::v1::GetInfoResponse info, b->remote->GetInfo());
    b->model_id = info.model().model_id();
    b->store_id = info.store().store_id();
    b->segmenter_id = info.segmenter().segmenter_id();
    b->segmenter_threshold = info.segmenter().logit_threshold();
    if (SegmentsLearned(o) && b->segmenter_id.empty()) {
      return absl::FailedPreconditionError(
          absl::StrCat("--segment learned: the vicx-server at ", ep.translator,
                       " has no learned segmenter (start it with --segmenter DIR)"));
    }
    return b;
  }
  VICX_ASSIGN_OR_RETURN(b->local, LoadTranslator(o.model_dir, o.store_dir));
  b->model_id = b->local.translator->model_id();
  b->store_id = b->local.store->id();
  if (SegmentsLearned(o)) {
    auto seg = ArmSegmenter::Load(o.segmenter_dir);
    if (!seg.ok()) {
      return absl::Status(seg.status().code(),
                          absl::StrCat("--segmenter: ", seg.status().message()));
    }
    b->segmenter = std::move(*seg);
    b->segmenter_id = b->segmenter->sha256();
    b->segmenter_threshold = b->segmenter->logit_threshold();
  }
  return b;
}

absl::StatusOr<std::unique_ptr<VideoPlanner>> MakePlanner(const EvalOptions& o,
                                                          const std::string& spec,
                                                          bool raw_frames) {
  if (spec == "oracle") {
    OracleOptions oo;
    oo.profile = o.profile;
    oo.full_scene = o.full_scene;
    oo.render = o.render;
    oo.scene_dir = o.scene_dir;
    VICX_ASSIGN_OR_RETURN(std::unique_ptr<OraclePlanner> p, OraclePlanner::Create(oo));
    return std::unique_ptr<VideoPlanner>(std::move(p));
  }
  if (spec.rfind("grpc://", 0) == 0) {
    GrpcPlannerOptions go;
    go.address = spec.substr(7);
    go.raw_frames = raw_frames;
    go.max_attempts = kEndpointAttempts;
    VICX_ASSIGN_OR_RETURN(std::unique_ptr<GrpcPlanner> p, GrpcPlanner::Connect(go));
    VICX_RETURN_IF_ERROR(p->WaitForServing(std::chrono::seconds(60)));
    return std::unique_ptr<VideoPlanner>(std::move(p));
  }
  if (spec.rfind("http://", 0) == 0) {
    HttpPlannerOptions ho;
    ho.url = spec;
    VICX_ASSIGN_OR_RETURN(std::unique_ptr<HttpPlanner> p, HttpPlanner::Create(ho));
    return std::unique_ptr<VideoPlanner>(std::move(p));
  }
  return absl::InvalidArgumentError(
      absl::StrCat("--planner: '", spec,
                   "' is not videogen, oracle, grpc://HOST:PORT or http://HOST:PORT/PATH"));
}

// OUT/videos/TASK_EMBODIMENT_TRANSLATOR_SEED.mp4 (the run key with '/' and ':' as '_').
std::string VideoPath(const std::string& out_dir, const EvalRun& run) {
  return JoinPath(
      out_dir,
      absl::StrCat("videos/", absl::StrReplaceAll(run.Key(), {{"/", "_"}, {":", "_"}}), ".mp4"));
}

// Everything one worker process holds: its scenes, planner and translation backend.
class EvalWorker {
 public:
  static absl::StatusOr<std::unique_ptr<EvalWorker>> Create(const EvalOptions& o,
                                                            const Endpoints& ep) {
    SetMathThreads(1);  // parallelism is across worker processes
    std::unique_ptr<EvalWorker> w(new EvalWorker(o));
    VICX_ASSIGN_OR_RETURN(w->backend_, MakeBackend(o, ep));
    VICX_ASSIGN_OR_RETURN(w->planner_, MakePlanner(o, ep.planner, ep.local_planner));
    w->raw_frames_ = ep.local_translator;
    return w;
  }

  absl::StatusOr<RunRecord> Run(const EvalRun& run) {
    const auto t0 = std::chrono::steady_clock::now();
    VICX_ASSIGN_OR_RETURN(RenderedSim * sim, sims_.Get(run.task, run.embodiment));
    ClosedLoopOptions co;
    co.budget = o_.budget;
    co.horizon = o_.horizon;
    co.seed = run.seed;
    VICX_ASSIGN_OR_RETURN(co.prompt, LoadPrompt(o_.prompts_dir, run.task, run.embodiment));
    const TranslateFn translate =
        MakeTranslateFn(run.translator,
                        TranslationBackend{backend_->local.translator.get(), backend_->remote.get(),
                                           raw_frames_, backend_->segmenter.get()},
                        o_.segment, run.embodiment);
    // Every state the translator gives, in order, into the record's digest.
    Sha256 states;
    const TranslateFn fn = [&](const PlanVideo& plan) -> absl::StatusOr<std::vector<RobotState>> {
      VICX_ASSIGN_OR_RETURN(std::vector<RobotState> s, translate(plan));
      for (const RobotState& x : s) states.Update(x.data(), sizeof(float) * x.size());
      return s;
    };
    sim->env->Reset(run.seed);
    std::unique_ptr<RunVideo> video;
    if (o_.videos) {
      VICX_ASSIGN_OR_RETURN(
          video, RunVideo::Open(VideoPath(o_.out_dir, run), *sim->env, *sim->renderer, run.Key()));
      co.observer = video.get();
    }
    VICX_ASSIGN_OR_RETURN(ClosedLoopResult r,
                          RunClosedLoop(*sim->env, *sim->renderer, *planner_, fn, co));
    if (video) VICX_RETURN_IF_ERROR(video->Finish());
    RunRecord rec;
    rec.run = run;
    rec.success = r.success;
    rec.cycles = r.cycles;
    rec.steps = r.steps;
    for (const CycleRecord& c : r.per_cycle) rec.cycle_steps.push_back(c.steps);
    rec.states_sha256 = states.HexDigest();
    rec.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return rec;
  }

 private:
  explicit EvalWorker(const EvalOptions& o) : o_(o), sims_(o.scene_dir, o.render) {}
  const EvalOptions& o_;
  std::unique_ptr<Backend> backend_;
  std::unique_ptr<VideoPlanner> planner_;
  bool raw_frames_ = false;
  RenderedSimCache sims_;
};

absl::Status Validate(const EvalOptions& o) {
  VICX_RETURN_IF_ERROR(Required(o.out_dir, "--out", "an output directory"));
  if (o.budget < 1 || o.budget > 100)
    return absl::InvalidArgumentError("--budget: must be within 1..100");
  if (o.horizon < 1 || o.horizon > 511)
    return absl::InvalidArgumentError("--horizon: must be within 1..511");
  if (o.workers < 1 || o.workers > 64)
    return absl::InvalidArgumentError("--workers: must be within 1..64");
  VICX_RETURN_IF_ERROR(ValidateProfile(o.profile));
  if (NeedsTranslation(o.grid) && o.server.empty() && o.store_dir.empty()) {
    return absl::InvalidArgumentError(
        "--store: a reference store is required for the learned translators (or --server "
        "HOST:PORT of a running vicx-server)");
  }
  if (!o.server.empty() && o.in_process) {
    return absl::InvalidArgumentError("--in-process: not with --server");
  }
  for (sim::Embodiment e : o.grid.embodiments) {
    VICX_RETURN_IF_ERROR(sim::CheckSceneKind(e, !o.scene_dir.empty(), "--embodiments"));
  }
  if (!o.scene_dir.empty()) {
    for (const std::string& task : o.grid.tasks) {
      VICX_RETURN_IF_ERROR(sim::MetaWorldScenePath(o.scene_dir, task).status());
    }
  }
  return absl::OkStatus();
}

// A job that failed while one of our local services had died says so: the workers only see
// refused connections once their retries run out, which names neither the cause nor the log.
absl::Status NameDeadServices(std::initializer_list<ServiceProcess*> services, absl::Status st) {
  if (st.ok()) return st;
  std::string dead;
  for (ServiceProcess* s : services) {
    if (s == nullptr) continue;
    if (absl::Status running = s->CheckRunning(); !running.ok()) {
      absl::StrAppend(&dead, "; ", running.message());
    }
  }
  if (dead.empty()) return st;
  return absl::Status(st.code(), absl::StrCat(st.message(), dead,
                                              " (finished runs are kept: the same command "
                                              "resumes)"));
}

}  // namespace

absl::StatusOr<std::string> LoadPrompt(const std::string& dir, const std::string& task,
                                       sim::Embodiment embodiment) {
  auto text = ReadFile(JoinPath(dir, task + ".txt"));
  if (!text.ok()) {
    return absl::NotFoundError(absl::StrCat("prompt for '", task, "': ", text.status().message(),
                                            " (--prompts DIR holds one TASK.txt per task)"));
  }
  const char* robot = "a red Sawyer-style robot arm with a parallel-jaw gripper";
  const char* scene = "a wooden tabletop";
  if (embodiment == sim::Embodiment::kIndustrial) {
    robot = "a boxy orange industrial robot arm with a parallel-jaw gripper";
    scene = "a grey checkered tabletop under cooler lighting";
  } else if (embodiment == sim::Embodiment::kMetaWorld) {
    robot = "a red Sawyer robot arm with a two-finger gripper";
    scene = "a grey tabletop in a simulated lab";
  } else if (embodiment.kind == sim::EmbodimentKind::kFamily) {
    // A family arm's look is drawn, not named: the prompt says only what every one of them is.
    robot = "a robot arm with a parallel-jaw gripper";
    scene = "a tabletop";
  }
  return absl::StrReplaceAll(*text, {{"{robot}", robot}, {"{scene}", scene}});
}

absl::StatusOr<EvalSummary> RunEval(const EvalOptions& o) {
  VICX_RETURN_IF_ERROR(Validate(o));
  const auto t0 = std::chrono::steady_clock::now();
  VICX_ASSIGN_OR_RETURN(std::vector<EvalRun> all, ExpandGrid(o.grid));
  const std::vector<EvalRun> runs = SelectShard(all, o.shard);
  for (const EvalRun& r : runs) {  // every prompt present before anything starts
    VICX_RETURN_IF_ERROR(LoadPrompt(o.prompts_dir, r.task, r.embodiment).status());
  }
  VICX_RETURN_IF_ERROR(MakeDirs(JoinPath(o.out_dir, "logs")));
  if (o.videos) VICX_RETURN_IF_ERROR(MakeDirs(JoinPath(o.out_dir, "videos")));
  VICX_ASSIGN_OR_RETURN(FileLock lock, FileLock::Acquire(JoinPath(o.out_dir, ".lock")));

  // Local services first (they are separate programs, so forking workers after is safe).
  Endpoints ep;
  std::unique_ptr<ServiceProcess> server, videogen;
  if (NeedsTranslation(o.grid)) {
    if (!o.server.empty()) {
      ep.translator = o.server;
    } else if (!o.in_process) {
      VICX_ASSIGN_OR_RETURN(std::string bin, SiblingBinary("vicx-server"));
      std::vector<std::string> args = {"--store",   o.store_dir,        "--model",
                                       o.model_dir, "--metrics-listen", ""};
      if (!o.ann_index.empty()) args.insert(args.end(), {"--ann-index", o.ann_index});
      if (SegmentsLearned(o)) args.insert(args.end(), {"--segmenter", o.segmenter_dir});
      spdlog::info("eval: starting vicx-server (log: {})",
                   JoinPath(o.out_dir, "logs/vicx-server.log"));
      VICX_ASSIGN_OR_RETURN(
          server, ServiceProcess::Start(bin, args, JoinPath(o.out_dir, "logs/vicx-server.log"),
                                        std::chrono::seconds(600)));
      ep.translator = server->address();
      ep.local_translator = true;
    }
  }
  json planner_settings;
  if (o.planner == "videogen") {
    VICX_ASSIGN_OR_RETURN(std::string bin, SiblingBinary("vicx-videogen"));
    std::vector<std::string> args = DegradationFlags::ToArgs(o.profile);
    args.insert(args.end(),
                {"--width", absl::StrCat(o.render.width), "--height", absl::StrCat(o.render.height),
                 "--camera", o.render.camera, "--max-concurrent", absl::StrCat(o.workers)});
    if (o.full_scene) args.push_back("--full-scene");
    if (!o.scene_dir.empty()) args.insert(args.end(), {"--scene-dir", o.scene_dir});
    VICX_ASSIGN_OR_RETURN(
        videogen, ServiceProcess::Start(bin, args, JoinPath(o.out_dir, "logs/vicx-videogen.log"),
                                        std::chrono::seconds(60)));
    ep.planner = "grpc://" + videogen->address();
    ep.local_planner = true;
    planner_settings = {{"kind", "oracle"}, {"profile", ProfileJson(o.profile)}};
  } else if (o.planner == "oracle") {
    ep.planner = "oracle";
    planner_settings = {{"kind", "oracle"}, {"profile", ProfileJson(o.profile)}};
  } else {
    ep.planner = o.planner;
    planner_settings = {{"kind", "external"}, {"endpoint", o.planner}};
  }

  // The translation backend's identity goes into the settings; found by a worker-like process.
  std::string ids;
  VICX_RETURN_IF_ERROR(NameDeadServices(
      {server.get(), videogen.get()},
      RunForked(
          "eval (probe)", 1, 1,
          [&]() -> absl::StatusOr<JobRunner> {
            SetMathThreads(1);
            return JobRunner([&](size_t) -> absl::StatusOr<std::string> {
              VICX_ASSIGN_OR_RETURN(std::unique_ptr<Backend> b, MakeBackend(o, ep));
              return json({{"model_id", b->model_id},
                           {"store_id", b->store_id},
                           {"segmenter_id", b->segmenter_id},
                           {"segmenter_threshold", b->segmenter_threshold}})
                  .dump();
            });
          },
          [&](size_t, const std::string& r) {
            ids = r;
            return absl::OkStatus();
          })));
  const json id = json::parse(ids, nullptr, false);
  if (id.is_discarded()) return absl::InternalError("eval: bad probe result");
  const json settings = {{"budget", o.budget},
                         {"horizon", o.horizon},
                         {"planner", planner_settings},
                         {"full_scene", o.full_scene},
                         {"segment", o.full_scene ? SegmentMethodName(o.segment) : "arm-only"},
                         {"segmenter_id", id.value("segmenter_id", "")},
                         {"segmenter_threshold", id.value("segmenter_threshold", 0.0)},
                         {"render", {o.render.width, o.render.height, o.render.camera}},
                         {"scenes", o.scene_dir.empty() ? "vicx" : "metaworld"},
                         {"model_id", id.value("model_id", "")},
                         {"store_id", id.value("store_id", "")}};
  const std::string log_path = JoinPath(o.out_dir, "runs.jsonl");
  VICX_ASSIGN_OR_RETURN(RunLog log, RunLog::Open(log_path, settings));

  EvalSummary sum;
  std::vector<EvalRun> pending;
  for (const EvalRun& r : runs) {
    ++sum.planned;
    if (log.done().count(r.Key())) {
      ++sum.already_done;
    } else if (o.max_new_runs < 0 || int(pending.size()) < o.max_new_runs) {
      pending.push_back(r);
    }
  }
  spdlog::info("eval: {} runs in this shard, {} done already, {} to run on {} workers", sum.planned,
               sum.already_done, pending.size(),
               std::min<size_t>(size_t(o.workers), pending.size()));
  std::unique_ptr<Progress> progress;
  if (o.progress) progress = std::make_unique<Progress>("eval", sum.planned, sum.already_done);
  if (!pending.empty()) {
    VICX_RETURN_IF_ERROR(NameDeadServices(
        {server.get(), videogen.get()},
        RunForked(
            "eval", o.workers, pending.size(),
            [&]() -> absl::StatusOr<JobRunner> {
              VICX_ASSIGN_OR_RETURN(std::shared_ptr<EvalWorker> w, EvalWorker::Create(o, ep));
              return JobRunner([w, &pending](size_t j) -> absl::StatusOr<std::string> {
                auto rec = w->Run(pending[j]);
                if (!rec.ok()) {
                  return absl::Status(
                      rec.status().code(),
                      absl::StrCat("run ", pending[j].Key(), ": ", rec.status().message()));
                }
                return RecordToJson(*rec).dump();
              });
            },
            [&](size_t, const std::string& line) -> absl::Status {
              const json j = json::parse(line, nullptr, false);
              if (j.is_discarded()) return absl::InternalError("eval: a worker sent a bad record");
              VICX_ASSIGN_OR_RETURN(RunRecord rec, RecordFromJson(j));
              VICX_RETURN_IF_ERROR(log.Append(rec));
              ++sum.ran;
              if (progress) progress->Advance(1, rec.cycles);
              return absl::OkStatus();
            })));
  }
  if (progress) progress->Finish();
  sum.complete = sum.already_done + sum.ran == sum.planned;
  VICX_ASSIGN_OR_RETURN(RunLogContents contents, ReadRunLog(log_path));
  VICX_ASSIGN_OR_RETURN(sum.report_md, WriteEvalReport(contents, o.out_dir));
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

}  // namespace vicx
