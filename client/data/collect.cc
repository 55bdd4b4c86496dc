#include "client/data/collect.h"

#include <algorithm>

#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <set>

#include <nlohmann/json.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "core/base/file_util.h"
#include "core/base/flags.h"
#include "core/base/forked_workers.h"
#include "core/base/progress.h"
#include "core/base/status_macros.h"
#include "core/data/dataset.h"
#include "sim/env.h"
#include "sim/expert_rollout.h"
#include "sim/renderer.h"
#include "sim/task_registry.h"

namespace vicx {
namespace {

using nlohmann::json;

struct Job {
  std::string task;
  uint64_t seed;
  sim::Embodiment embodiment;
  std::string id;
};

// The plan's arms, in order: one name or several comma-separated, none twice.
absl::StatusOr<std::vector<sim::Embodiment>> PlanArms(const std::string& spec) {
  std::vector<sim::Embodiment> arms;
  for (absl::string_view item : absl::StrSplit(spec, ',')) {
    auto e = sim::ParseEmbodiment(std::string(item));
    if (!e.ok()) return UnderFlag(e.status(), "--embodiment");
    if (std::find(arms.begin(), arms.end(), *e) != arms.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat("--embodiment: '", sim::EmbodimentName(*e), "' given twice"));
    }
    arms.push_back(*e);
  }
  return arms;
}

// Episodes of different tasks differ in length several-fold (reach ~20 steps, the sweeps
// hundreds), and the plan lists them task by task: run them interleaved, each task spread evenly
// over the run, so that the frame rate and the ETA are representative from the start. Each
// episode is a function of its task and seed alone and the manifest keeps the plan's order, so
// the dataset is the same.
std::vector<Job> Interleaved(std::vector<Job> jobs) {
  std::map<std::string, int64_t> count, seen;
  for (const Job& j : jobs) ++count[j.task];
  std::vector<std::pair<double, size_t>> order;
  for (size_t i = 0; i < jobs.size(); ++i) {
    const Job& j = jobs[i];
    order.push_back({(double(seen[j.task]++) + 0.5) / double(count[j.task]), i});
  }
  std::stable_sort(order.begin(), order.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Job> out;
  for (const auto& [_, i] : order) out.push_back(std::move(jobs[i]));
  return out;
}

// The frames the episodes not yet finished will take: each its task's mean so far (the mean of
// all tasks for one not seen yet).
class FramesLeft {
 public:
  explicit FramesLeft(const std::vector<Job>& jobs) {
    for (const Job& j : jobs) ++left_[j.task];
  }
  int64_t Finished(const std::string& task, int64_t frames) {
    --left_[task];
    Mean& m = means_[task];
    m.frames += frames;
    ++m.episodes;
    all_.frames += frames;
    ++all_.episodes;
    double estimate = 0;
    for (const auto& [t, n] : left_) {
      const auto it = means_.find(t);
      estimate += double(n) * (it != means_.end() ? it->second.value() : all_.value());
    }
    return int64_t(estimate);
  }

 private:
  struct Mean {
    int64_t frames = 0, episodes = 0;
    double value() const { return episodes > 0 ? double(frames) / double(episodes) : 0.0; }
  };
  std::map<std::string, int64_t> left_;
  std::map<std::string, Mean> means_;
  Mean all_;
};

json PlanJson(const CollectOptions& o) {
  json tasks = json::array();
  for (const auto& [t, n] : o.tasks) tasks.push_back({t, n});
  return {{"tasks", tasks},   {"embodiment", o.embodiment}, {"seed_start", o.seed_start},
          {"width", o.width}, {"height", o.height},         {"camera", o.camera},
          {"rgb", o.rgb},     {"scene_dir", o.scene_dir},   {"masks", o.masks}};
}

// The plan's arms, once every option is checked.
absl::StatusOr<std::vector<sim::Embodiment>> ValidateOptions(const CollectOptions& o) {
  if (o.out_dir.empty())
    return absl::InvalidArgumentError("--out: an output directory is required");
  if (o.tasks.empty()) return absl::InvalidArgumentError("--tasks: at least one task is required");
  const auto known = sim::AllTaskNames();
  std::set<std::string> seen;
  for (const auto& [t, n] : o.tasks) {
    if (std::find(known.begin(), known.end(), t) == known.end()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--tasks: unknown task '", t, "' (known: ", absl::StrJoin(known, ", "), ")"));
    }
    if (!seen.insert(t).second)
      return absl::InvalidArgumentError(absl::StrCat("--tasks: '", t, "' given twice"));
    if (n < 0 || n > 1000000) {
      return absl::InvalidArgumentError(
          absl::StrCat("--tasks: count for '", t, "' must be within 0..1000000"));
    }
  }
  VICX_ASSIGN_OR_RETURN(std::vector<sim::Embodiment> arms, PlanArms(o.embodiment));
  if (o.width < 16 || o.height < 16 || o.width > kMaxFrameSide || o.height > kMaxFrameSide) {
    return absl::InvalidArgumentError(
        absl::StrCat("--width/--height: must be within 16..", kMaxFrameSide));
  }
  if (o.workers < 1 || o.workers > 64)
    return absl::InvalidArgumentError("--workers: must be within 1..64");
  if (auto g = sim::ParseGlBackend(o.gl); !g.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("--gl: ", g.status().message()));
  }
  // Compile every task's scene (no GL needed) so that a bad --scene-dir or --camera fails
  // now, before the plan is recorded, and not in a worker halfway through.
  for (const sim::Embodiment arm : arms) {
    for (const auto& [t, n] : o.tasks) {
      sim::EnvOptions eo;
      eo.task = t;
      eo.embodiment = arm;
      eo.scene_dir = o.scene_dir;
      auto env = sim::Env::Create(eo);
      if (!env.ok()) return UnderFlag(env.status(), absl::StrCat("--tasks: task '", t, "'"));
      if (mj_name2id((*env)->model(), mjOBJ_CAMERA, o.camera.c_str()) < 0) {
        return absl::InvalidArgumentError(
            absl::StrCat("--camera: the scene of task '", t, "' has no camera '", o.camera, "'"));
      }
    }
  }
  return arms;
}

// Creates or checks OUT/collect.json so that a resumed run continues the same plan.
absl::Status CheckPlan(const std::string& out_dir, const json& plan) {
  const std::string path = JoinPath(out_dir, "collect.json");
  const std::string text_new = plan.dump(1, ' ', false, json::error_handler_t::replace);
  if (!PathExists(path)) return WriteFileAtomic(path, text_new);
  VICX_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  json old = json::parse(text, nullptr, false);
  if (old.is_discarded() || !old.is_object()) {
    return absl::DataLossError(
        absl::StrCat("'", path, "' is not valid JSON; remove it to start over"));
  }
  // Plans from before masks were collected hold no "masks": they had none.
  const auto recorded = [&](const std::string& k) -> json {
    if (old.contains(k)) return old[k];
    return k == "masks" ? json(false) : json();
  };
  std::vector<std::string> diff;
  for (const auto& [k, v] : plan.items()) {
    if (recorded(k) != v) diff.push_back(k);
  }
  if (!diff.empty()) {
    return absl::FailedPreconditionError(absl::StrCat(
        "'", out_dir, "' holds a collection with a different plan (", absl::StrJoin(diff, ", "),
        " differ); use the same flags to resume, or another --out"));
  }
  return absl::OkStatus();
}

// Per-process simulation state: one env and renderer per task and arm, created on first use.
class Worker {
 public:
  explicit Worker(const CollectOptions& o) : o_(o) {}

  absl::StatusOr<RolloutResult> Run(const Job& job) {
    const std::string name = sim::EmbodimentName(job.embodiment);
    const std::string key = absl::StrCat(job.task, "/", name);
    auto it = sims_.find(key);
    if (it == sims_.end()) {
      // Each scene holds a GL context and its buffers (tens of MB): with many arms a worker
      // keeps only the scenes it used last.
      if (sims_.size() >= kMaxCachedScenes) {
        auto oldest = sims_.begin();
        for (auto s = sims_.begin(); s != sims_.end(); ++s) {
          if (s->second.last_used < oldest->second.last_used) oldest = s;
        }
        sims_.erase(oldest);
      }
      RenderedSimOptions so;
      so.task = job.task;
      so.embodiment = job.embodiment;
      so.scene_dir = o_.scene_dir;
      so.render.width = o_.width;
      so.render.height = o_.height;
      so.render.camera = o_.camera;
      so.render.backend = *sim::ParseGlBackend(o_.gl);
      VICX_ASSIGN_OR_RETURN(RenderedSim rs, MakeRenderedSim(so));
      it = sims_.emplace(key, CachedScene{std::move(rs), 0}).first;
    }
    it->second.last_used = ++uses_;
    EpisodeMeta meta;
    meta.id = job.id;
    meta.task = job.task;
    meta.embodiment = name;
    meta.seed = job.seed;
    meta.camera = o_.camera;
    meta.width = o_.width;
    meta.height = o_.height;
    meta.has_rgb = o_.rgb;
    meta.has_mask = o_.masks;
    VICX_ASSIGN_OR_RETURN(EpisodeWriter writer, EpisodeWriter::Begin(o_.out_dir, meta));
    VICX_ASSIGN_OR_RETURN(
        RolloutResult r, RunExpertRollout(*it->second.sim.env, *it->second.sim.renderer, job.seed,
                                          [&](const sim::Frame& f, const RobotState& s) {
                                            return writer.AddFrame(f.arm_only,
                                                                   o_.rgb ? &f.rgb : nullptr,
                                                                   o_.masks ? &f.mask : nullptr, s);
                                          }));
    VICX_RETURN_IF_ERROR(writer.Commit(r.success, r.success_step));
    return r;
  }

 private:
  static constexpr size_t kMaxCachedScenes = 16;
  struct CachedScene {
    RenderedSim sim;
    uint64_t last_used = 0;
  };
  const CollectOptions& o_;
  std::map<std::string, CachedScene> sims_;
  uint64_t uses_ = 0;
};

}  // namespace

absl::StatusOr<std::vector<std::pair<std::string, int64_t>>> ParseTaskCounts(
    const std::string& spec, int64_t default_count) {
  std::vector<std::pair<std::string, int64_t>> out;
  for (absl::string_view item : absl::StrSplit(spec, ',', absl::SkipWhitespace())) {
    std::vector<std::string> kv = absl::StrSplit(item, ':');
    int64_t n = default_count;
    if (kv.size() > 2 || kv[0].empty() || (kv.size() == 2 && !absl::SimpleAtoi(kv[1], &n))) {
      return absl::InvalidArgumentError(
          absl::StrCat("--tasks: '", item, "' is not TASK or TASK:COUNT"));
    }
    out.emplace_back(kv[0], n);
  }
  if (out.empty()) return absl::InvalidArgumentError("--tasks: no tasks given");
  return out;
}

absl::StatusOr<CollectSummary> RunCollect(const CollectOptions& o) {
  VICX_ASSIGN_OR_RETURN(const std::vector<sim::Embodiment> arms, ValidateOptions(o));
  const auto t0 = std::chrono::steady_clock::now();
  VICX_RETURN_IF_ERROR(MakeDirs(JoinPath(o.out_dir, "episodes")));
  VICX_ASSIGN_OR_RETURN(FileLock lock, FileLock::Acquire(JoinPath(o.out_dir, ".lock")));
  const json plan = PlanJson(o);
  VICX_RETURN_IF_ERROR(CheckPlan(o.out_dir, plan));

  VICX_ASSIGN_OR_RETURN(std::vector<std::string> present, ListDir(JoinPath(o.out_dir, "episodes")));
  const std::set<std::string> done(present.begin(), present.end());
  CollectSummary sum;
  std::vector<Job> pending;
  std::vector<std::string> planned_ids;
  for (const auto& [task, count] : o.tasks) {
    for (int64_t i = 0; i < count; ++i) {
      for (const sim::Embodiment arm : arms) {
        const uint64_t seed = o.seed_start + uint64_t(i);
        Job j{task, seed, arm, EpisodeId(task, sim::EmbodimentName(arm), seed)};
        ++sum.planned;
        planned_ids.push_back(j.id);
        if (done.count(j.id)) {
          ++sum.already_done;
        } else if (o.max_new_episodes < 0 || int64_t(pending.size()) < o.max_new_episodes) {
          pending.push_back(std::move(j));
        }
      }
    }
  }
  pending = Interleaved(std::move(pending));
  std::unique_ptr<Progress> progress;
  if (o.progress) progress = std::make_unique<Progress>("collect", sum.planned, sum.already_done);
  FramesLeft frames_left(pending);
  auto finished = [&](const Job& j, int64_t frames) {
    ++sum.collected;
    sum.frames_collected += frames;
    const int64_t left = frames_left.Finished(j.task, frames);
    if (progress) {
      progress->SetRemainingItems(left);
      progress->Advance(1, frames);
    }
  };
  if (o.workers == 1) {
    Worker worker(o);
    for (const Job& j : pending) {
      auto r = worker.Run(j);
      if (!r.ok())
        return absl::Status(r.status().code(),
                            absl::StrCat("episode ", j.id, ": ", r.status().message()));
      finished(j, r->frames);
    }
  } else if (!pending.empty()) {
    // Each worker reports "FRAMES" per committed episode; the episodes are on disk already.
    auto make_runner = [&]() -> absl::StatusOr<JobRunner> {
      auto worker = std::make_shared<Worker>(o);
      return JobRunner([worker, &pending](size_t j) -> absl::StatusOr<std::string> {
        auto r = worker->Run(pending[j]);
        if (!r.ok()) {
          return absl::Status(r.status().code(),
                              absl::StrCat("episode ", pending[j].id, ": ", r.status().message()));
        }
        return absl::StrCat(r->frames);
      });
    };
    auto on_result = [&](size_t j, const std::string& frames) -> absl::Status {
      int64_t f = 0;
      if (!absl::SimpleAtoi(frames, &f)) return absl::InternalError("collect: bad worker report");
      finished(pending[j], f);
      return absl::OkStatus();
    };
    VICX_RETURN_IF_ERROR(RunForked("collect", o.workers, pending.size(), make_runner, on_result));
  }
  if (progress) progress->Finish();
  sum.complete = sum.already_done + sum.collected == sum.planned;
  if (sum.complete) {
    VICX_ASSIGN_OR_RETURN(
        DatasetManifest man,
        WriteManifest(o.out_dir, plan.dump(-1, ' ', false, json::error_handler_t::replace),
                      planned_ids));
    // Episodes committed by an earlier run must match the plan they are resumed under.
    if (man.width != o.width || man.height != o.height || man.camera != o.camera) {
      return absl::FailedPreconditionError(
          absl::StrCat("episodes in '", o.out_dir, "' were rendered at ", man.width, "x",
                       man.height, " from '", man.camera, "', not as planned"));
    }
    sum.total_frames = man.total_frames;
    for (const auto& e : man.episodes) {
      auto planned_arm = sim::ParseEmbodiment(e.embodiment);
      if (!planned_arm.ok() || std::find(arms.begin(), arms.end(), *planned_arm) == arms.end() ||
          e.has_rgb != o.rgb || e.has_mask != o.masks) {
        return absl::FailedPreconditionError(absl::StrCat(
            "episode '", e.id, "' does not match the plan (embodiment, --rgb or --masks)"));
      }
      sum.failures += !e.success;
    }
  }
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

}  // namespace vicx
