#include "client/model/eval_translation.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>
#include <utility>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/base/file_util.h"
#include "core/base/progress.h"
#include "core/base/status_macros.h"
#include "core/data/dataset.h"
#include "core/image/camera.h"
#include "core/image/segment.h"
#include "core/segmenter/arm_segmenter.h"
#include "core/translator/translator.h"
#include "sim/expert_rollout.h"
#include "sim/task_registry.h"

namespace vicx {
namespace {

// The predictors compared, in report order. The second is the first without the model's
// context gate and window agreement check, reported only for a model that has one of them
// (otherwise the two are the same): the network alone. The
// kNN baseline is the mean of the nearest references by cosine; the last is the mean of the
// references the gate re-ranked (what the first falls back to), reported only for a gate that
// re-ranks.
constexpr int kMethods = 5;
constexpr int kUngated = 1;
constexpr int kReranked = 4;
constexpr const char* kMethodNames[kMethods] = {"V2T-ICON N=%d", "V2T-ICON N=%d, no context gate",
                                                "V2T-ICON N=0", "kNN top-%d",
                                                "kNN top-%d of the gate's re-ranked references"};

// xyz error split along the camera's line of sight through the true hand (depth, which one
// image point cannot fix) and across it (the part that moves the hand in the image).
struct Errors {
  std::vector<double> xyz_mm, gripper, along_sight_mm, across_sight_mm;
  void Add(const Errors& o) {
    for (auto [dst, src] : {std::pair{&xyz_mm, &o.xyz_mm},
                            {&gripper, &o.gripper},
                            {&along_sight_mm, &o.along_sight_mm},
                            {&across_sight_mm, &o.across_sight_mm}}) {
      dst->insert(dst->end(), src->begin(), src->end());
    }
  }
};

// Per frame, how far the query is from the pool and how far V2T-ICON moves away from its
// references: what tells an embodiment the model extrapolates on from one it knows.
struct Context {
  // Mean cosine similarity of the frame's references; |V2T-ICON N - kNN| xyz.
  std::vector<double> ref_similarity, correction_mm;
  void Add(const Context& o) {
    ref_similarity.insert(ref_similarity.end(), o.ref_similarity.begin(), o.ref_similarity.end());
    correction_mm.insert(correction_mm.end(), o.correction_mm.begin(), o.correction_mm.end());
  }
};

struct Summary {
  int64_t frames = 0;
  double mean = 0, median = 0, p95 = 0, gripper = 0, along_median = 0, across_median = 0;
};

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[size_t(std::lround(q * double(v.size() - 1)))];
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / double(v.size());
}

Summary Summarize(const Errors& e) {
  return {int64_t(e.xyz_mm.size()),        Mean(e.xyz_mm),  Quantile(e.xyz_mm, 0.5),
          Quantile(e.xyz_mm, 0.95),        Mean(e.gripper), Quantile(e.along_sight_mm, 0.5),
          Quantile(e.across_sight_mm, 0.5)};
}

// Per (embodiment, task): errors of each method, and the context figures.
struct TaskResult {
  std::array<Errors, kMethods> errors;
  Context context;
};
using Results = std::map<std::pair<std::string, std::string>, TaskResult>;

struct Job {
  std::string dataset, episode, task, embodiment;
  std::array<double, 3> camera{};  // where the dataset's camera is (world, m)
};

// Frame `i` as the model reads it: from the simulator's mask, or cut out of the full scene by
// `segmenter` when there is one.
absl::StatusOr<Image> QueryFrame(const Episode& ep, int i, const Translator& tr,
                                 const ArmSegmenter* segmenter) {
  if (segmenter == nullptr) return ReadModelFrame(ep, i, tr.encoder().reads_mask());
  if (!ep.meta.has_rgb) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--segmenter: episode '", ep.meta.id, "' has no full-scene frames (collect with --rgb)"));
  }
  VICX_ASSIGN_OR_RETURN(Image rgb, ReadPng(ep.RgbFramePath(i)));
  VICX_ASSIGN_OR_RETURN(Image mask, segmenter->Mask(rgb));
  if (tr.encoder().reads_mask()) return mask;
  return ArmOnlyUnderMask(rgb, mask);
}

absl::Status EvalEpisode(const Job& job, const Translator& tr, const ArmSegmenter* segmenter,
                         const EvalTranslationOptions& o, TaskResult* out) {
  VICX_ASSIGN_OR_RETURN(Episode ep,
                        ReadEpisode(JoinPath(JoinPath(job.dataset, "episodes"), job.episode)));
  std::vector<Image> frames(size_t(ep.meta.num_frames));
  for (int i = 0; i < ep.meta.num_frames; ++i) {
    Image& img = frames[size_t(i)];
    VICX_ASSIGN_OR_RETURN(img, QueryFrame(ep, i, tr, segmenter));
    if (o.query_morph != 0) {
      VICX_ASSIGN_OR_RETURN(img, MorphArm(img, o.query_morph));
    }
  }
  // As the server encodes them (with the arm masks its re-ranking may read), once for all.
  VICX_ASSIGN_OR_RETURN(const EncodedVideo video, tr.Encode(std::move(frames)));
  const bool gated = tr.calibration().gate.enabled || tr.calibration().window.enabled;
  TranslateOptions with_refs;
  with_refs.num_refs = o.num_refs;
  with_refs.overlap = o.overlap;
  // Held-out episodes are not in the store; should one be, it must not retrieve itself.
  with_refs.filter.exclude_episodes = {job.episode};
  with_refs.keep_refs = true;
  TranslateOptions no_refs = with_refs;
  no_refs.num_refs = 0;
  no_refs.keep_refs = false;
  TranslateOptions ungated = with_refs;
  ungated.context_gate = false;
  VICX_ASSIGN_OR_RETURN(const Translation a, tr.Translate(video, with_refs));
  VICX_ASSIGN_OR_RETURN(const Translation b, tr.Translate(video, no_refs));
  // Without a gate the ungated output is the gated one: no second read of every frame.
  Translation u;
  if (gated) {
    VICX_ASSIGN_OR_RETURN(u, tr.Translate(video, ungated));
  }
  // The kNN baseline (the nearest references' mean), and the mean of those the gate re-ranked.
  const std::vector<RobotState> reranked = tr.KnnStates(a.refs);
  const std::vector<RobotState> nearest = gated ? tr.KnnStates(u.refs) : reranked;
  const std::vector<RobotState>& network = gated ? u.states : a.states;
  const std::vector<RobotState>* preds[kMethods] = {&a.states, &network, &b.states, &nearest,
                                                    &reranked};
  for (int m = 0; m < kMethods; ++m) {
    for (int i = 0; i < ep.meta.num_frames; ++i) {
      const RobotState& p = (*preds[m])[size_t(i)];
      const RobotState& t = ep.states[size_t(i)];
      const double dx = p[0] - t[0], dy = p[1] - t[1], dz = p[2] - t[2];
      const double err = std::sqrt(dx * dx + dy * dy + dz * dz);
      Errors& e = out->errors[size_t(m)];
      e.xyz_mm.push_back(1000.0 * err);
      e.gripper.push_back(std::fabs(double(p[3]) - double(t[3])));
      double sight[3], len = 0;
      for (int k = 0; k < 3; ++k) {
        sight[k] = t[k] - job.camera[size_t(k)];
        len += sight[k] * sight[k];
      }
      len = std::sqrt(len);
      const double along =
          len > 0 ? std::fabs(dx * sight[0] + dy * sight[1] + dz * sight[2]) / len : 0.0;
      e.along_sight_mm.push_back(1000.0 * along);
      e.across_sight_mm.push_back(1000.0 * std::sqrt(std::max(0.0, err * err - along * along)));
    }
  }
  for (int i = 0; i < ep.meta.num_frames; ++i) {
    out->context.correction_mm.push_back(1000.0 *
                                         HandDistance(network[size_t(i)], reranked[size_t(i)]));
    out->context.ref_similarity.push_back(calib::MeanSimilarity(a.refs[size_t(i)]));
  }
  return absl::OkStatus();
}

// The network alone is named by what it goes without: the gate (as before window checks
// existed), the window check, or both.
std::string MethodName(int m, int n, const calib::Calibration& c) {
  if (m == kUngated && c.window.enabled) {
    return absl::StrFormat(c.gate.enabled ? "V2T-ICON N=%d, no context gate or window check"
                                          : "V2T-ICON N=%d, no window check",
                           n);
  }
  return absl::StrFormat(kMethodNames[m], n);
}

std::string Row(const std::string& label, const Summary& s) {
  return absl::StrFormat("| %s | %lld | %.1f | %.1f | %.1f | %.1f | %.1f | %.3f |\n", label,
                         (long long)s.frames, s.mean, s.median, s.p95, s.along_median,
                         s.across_median, s.gripper);
}

nlohmann::json SummaryJson(const Summary& s) {
  return {{"frames", s.frames},
          {"xyz_mean_mm", s.mean},
          {"xyz_median_mm", s.median},
          {"xyz_p95_mm", s.p95},
          {"xyz_along_sight_median_mm", s.along_median},
          {"xyz_across_sight_median_mm", s.across_median},
          {"gripper_mean_abs", s.gripper}};
}

// How similar the queries are to their references, and how far V2T-ICON's prediction lies
// from the references' mean, per task and group of one embodiment.
std::string ContextTable(const std::string& emb, const Results& results,
                         const std::set<std::string>& training, int num_refs,
                         nlohmann::json* report) {
  std::string md = absl::StrFormat(
      "| task | reference similarity median | reference similarity p5 "
      "| |network N=%d - kNN| median (mm) | |network N=%d - kNN| p95 (mm) |\n"
      "|---|---|---|---|---|\n",
      num_refs, num_refs);
  auto row = [&](const std::string& label, const Context& c) {
    const double sim50 = Quantile(c.ref_similarity, 0.5), sim5 = Quantile(c.ref_similarity, 0.05);
    const double c50 = Quantile(c.correction_mm, 0.5), c95 = Quantile(c.correction_mm, 0.95);
    absl::StrAppend(
        &md, absl::StrFormat("| %s | %.4f | %.4f | %.1f | %.1f |\n", label, sim50, sim5, c50, c95));
    (*report)["context"].push_back({{"embodiment", emb},
                                    {"group", label},
                                    {"ref_similarity_median", sim50},
                                    {"ref_similarity_p5", sim5},
                                    {"correction_median_mm", c50},
                                    {"correction_p95_mm", c95}});
  };
  Context unseen, trained;
  for (const auto& [key, res] : results) {
    if (key.first != emb) continue;
    row(key.second, res.context);
    (training.count(key.second) ? trained : unseen).Add(res.context);
  }
  if (!unseen.correction_mm.empty()) row("*unseen tasks*", unseen);
  if (!trained.correction_mm.empty()) row("*training tasks (new seeds)*", trained);
  return md + "\n";
}

}  // namespace

absl::StatusOr<std::string> RunEvalTranslation(const EvalTranslationOptions& o) {
  if (o.datasets.empty()) return absl::InvalidArgumentError("--datasets: at least one is needed");
  if (o.threads < 1 || o.threads > 64)
    return absl::InvalidArgumentError("--threads: must be within 1..64");
  VICX_ASSIGN_OR_RETURN(LoadedTranslator loaded, LoadTranslator(o.model_dir, o.store_dir));
  const Translator& tr = *loaded.translator;
  const ReferenceStore& store = *loaded.store;
  std::unique_ptr<ArmSegmenter> segmenter;
  if (!o.segmenter_dir.empty()) {
    auto seg = ArmSegmenter::Load(o.segmenter_dir);
    if (!seg.ok()) {
      return absl::Status(seg.status().code(),
                          absl::StrCat("--segmenter: ", seg.status().message()));
    }
    segmenter = std::move(*seg);
    if (!std::isnan(o.segmenter_threshold)) segmenter->set_logit_threshold(o.segmenter_threshold);
  }
  const v2t::ModelMeta& meta = tr.engine().meta();
  const calib::ContextGate& gate = tr.calibration().gate;
  const calib::WindowAgreement& window = tr.calibration().window;
  if (o.num_refs < 1 || o.num_refs > meta.arch.max_refs)
    return absl::InvalidArgumentError(
        absl::StrCat("--refs: must be within 1..", meta.arch.max_refs));

  const std::set<std::string> only(o.tasks.begin(), o.tasks.end());
  std::vector<Job> jobs;
  std::set<std::string> seen_tasks;
  for (const std::string& d : o.datasets) {
    VICX_ASSIGN_OR_RETURN(DatasetManifest man, ReadManifest(d));
    VICX_ASSIGN_OR_RETURN(const CameraMatrix camera, DatasetCamera(man));
    const std::optional<std::array<double, 3>> centre = CameraCentre(camera);
    if (!centre) {
      return absl::InternalError(absl::StrCat("--datasets: '", d, "': camera '", man.camera,
                                              "' has no centre (not a perspective camera)"));
    }
    for (const EpisodeMeta& e : man.episodes) {
      if (!only.empty() && !only.count(e.task)) continue;
      jobs.push_back({d, e.id, e.task, e.embodiment, *centre});
      seen_tasks.insert(e.task);
    }
  }
  for (const std::string& t : only) {
    if (!seen_tasks.count(t))
      return absl::InvalidArgumentError(absl::StrCat("--tasks: no dataset has task '", t, "'"));
  }
  if (jobs.empty()) return absl::InvalidArgumentError("--datasets: no episodes to evaluate");

  // Each episode's errors are kept apart and joined in job order once all are done, so that
  // the sums behind the means do not depend on which thread finished first.
  std::vector<TaskResult> per_job(jobs.size());
  std::mutex mu;
  absl::Status error;
  std::atomic<size_t> next{0};
  std::unique_ptr<Progress> progress;
  if (o.progress) progress = std::make_unique<Progress>("eval", int64_t(jobs.size()), 0);
  auto work = [&] {
    for (size_t i; (i = next++) < jobs.size();) {
      absl::Status st = EvalEpisode(jobs[i], tr, segmenter.get(), o, &per_job[i]);
      std::lock_guard<std::mutex> lock(mu);
      if (!st.ok()) {
        if (error.ok())
          error = absl::Status(st.code(), absl::StrCat(jobs[i].episode, ": ", st.message()));
        return;
      }
      if (progress) progress->Advance(1, int64_t(per_job[i].errors[0].xyz_mm.size()));
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < o.threads; ++t) pool.emplace_back(work);
  for (auto& th : pool) th.join();
  VICX_RETURN_IF_ERROR(error);
  if (progress) progress->Finish();
  Results results;
  for (size_t i = 0; i < jobs.size(); ++i) {
    TaskResult& dst = results[{jobs[i].embodiment, jobs[i].task}];
    for (int m = 0; m < kMethods; ++m) dst.errors[size_t(m)].Add(per_job[i].errors[size_t(m)]);
    dst.context.Add(per_job[i].context);
  }

  const std::vector<std::string> train_list = sim::TrainingTaskNames();
  const std::set<std::string> training(train_list.begin(), train_list.end());
  const std::string queries =
      segmenter
          ? absl::StrFormat(
                "full-scene frames cut out by the learned segmenter %s (%s, "
                "logit threshold %g)",
                o.segmenter_dir, segmenter->sha256().substr(0, 16), segmenter->logit_threshold())
          : std::string("the simulator's masks");
  std::string md =
      absl::StrCat("## Translation accuracy: model ", o.model_dir, ", store ", o.store_dir, " (",
                   store.size(), " entries); queries: ", queries, "\n\n");
  nlohmann::json report = {{"model", o.model_dir},
                           {"store", o.store_dir},
                           {"queries", queries},
                           {"refs", o.num_refs},
                           {"overlap", o.overlap},
                           {"groups", nlohmann::json::array()},
                           {"context", nlohmann::json::array()}};
  std::set<std::string> embodiments;
  for (const auto& [key, _] : results) embodiments.insert(key.first);
  for (const std::string& emb : embodiments) {
    absl::StrAppend(&md, "### ", emb, " query videos\n\n",
                    "| task | frames | xyz mean (mm) | xyz median | xyz p95 | along sight median "
                    "| across sight median | gripper mean abs |\n",
                    "|---|---|---|---|---|---|---|---|\n");
    for (int m = 0; m < kMethods; ++m) {
      if (m == kUngated && !gate.enabled && !window.enabled) continue;
      if (m == kReranked && !(gate.enabled && gate.rerank_candidates > 0)) continue;
      Errors unseen, trained, all;
      absl::StrAppend(&md, "| **", MethodName(m, o.num_refs, tr.calibration()),
                      "** | | | | | | | |\n");
      for (const auto& [key, res] : results) {
        if (key.first != emb) continue;
        const Errors& errs = res.errors[size_t(m)];
        const bool is_training = training.count(key.second) > 0;
        const std::string label = key.second + (is_training ? " (training task)" : "");
        absl::StrAppend(&md, Row(label, Summarize(errs)));
        (is_training ? trained : unseen).Add(errs);
        all.Add(errs);
      }
      const std::pair<const char*, const Errors*> groups[] = {
          {"unseen tasks", &unseen}, {"training tasks (new seeds)", &trained}, {"all", &all}};
      for (const auto& [name, e] : groups) {
        if (e->xyz_mm.empty()) continue;
        const Summary s = Summarize(*e);
        absl::StrAppend(&md, Row(absl::StrCat("*", name, "*"), s));
        nlohmann::json g = SummaryJson(s);
        g.update({{"embodiment", emb},
                  {"method", MethodName(m, o.num_refs, tr.calibration())},
                  {"group", name}});
        report["groups"].push_back(std::move(g));
      }
      for (const auto& [key, res] : results) {
        if (key.first != emb) continue;
        nlohmann::json g = SummaryJson(Summarize(res.errors[size_t(m)]));
        g.update({{"embodiment", emb},
                  {"method", MethodName(m, o.num_refs, tr.calibration())},
                  {"task", key.second}});
        report["groups"].push_back(std::move(g));
      }
    }
    absl::StrAppend(&md, "\n", ContextTable(emb, results, training, o.num_refs, &report));
  }
  if (!o.report_json.empty()) {
    VICX_RETURN_IF_ERROR(WriteFileAtomic(o.report_json, report.dump(1)));
  }
  return md;
}

}  // namespace vicx
