// `vicx eval-translation`, `vicx eval-segmentation`, `vicx calibrate-gate`,
// `vicx calibrate-agreement`, `vicx fit-gripper`, `vicx model upgrade`: flags -> client/model/.
#include <cstdio>
#include <string>
#include <tuple>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "client/model/calibrate_agreement.h"
#include "client/model/calibrate_gate.h"
#include "client/model/calibrate_segmenter.h"
#include "client/model/eval_segmentation.h"
#include "client/model/eval_translation.h"
#include "client/model/fit_gripper.h"
#include "client/model/upgrade_model.h"
#include "client/tools/cli.h"
#include "core/base/math_threads.h"
#include "core/base/status_macros.h"
#include "sim/gl_context.h"

namespace vicx {
namespace {

// The flags the calibrate-* verbs share: the model whose calibration.json they write, the store
// it is served with, the validation datasets, N, search threads, --dry-run and --quiet.
template <typename Options>
class CalibrateFlags {
 public:
  CalibrateFlags(FlagSet* f, Options* o, const std::string& what, const std::string& datasets)
      : o_(o) {
    f->String("model", &o->model_dir,
              absl::StrCat("model directory whose calibration.json gets ", what, " (required)"));
    f->String("store", &o->store_dir, "reference store the model is served with (required)");
    f->String("datasets", &datasets_,
              absl::StrCat("comma-separated validation datasets: ", datasets, " (required)"));
    f->Int("refs", &o->num_refs, "references per frame (N)");
    f->Int("threads", &o->threads, "search threads");
    f->Bool("dry-run", &dry_run_,
            absl::StrCat("print ", what, ", leave calibration.json as it is"));
    f->Bool("quiet", &quiet_, "no progress bar");
  }

  // After parsing: the required flags are there, and the options take the rest.
  absl::Status Apply() {
    for (const auto& [value, flag, what] :
         {std::tuple{&o_->model_dir, "--model", "a model directory"},
          {&o_->store_dir, "--store", "a store directory"},
          {&datasets_, "--datasets", "a dataset directory"}}) {
      VICX_RETURN_IF_ERROR(Required(*value, flag, what));
    }
    o_->datasets = SplitList(datasets_);
    o_->write = !dry_run_;
    o_->progress = !quiet_;
    return absl::OkStatus();
  }

  // The end of the verb's summary line.
  const char* Outcome() const {
    return dry_run_ ? " (dry run: calibration.json unchanged)" : "; calibration.json written";
  }

 private:
  Options* o_;
  std::string datasets_;
  bool dry_run_ = false, quiet_ = false;
};

}  // namespace

int EvalTranslationCommand(int argc, char** argv) {
  EvalTranslationOptions o;
  std::string datasets, tasks, report;
  bool quiet = false;
  FlagSet f("vicx eval-translation",
            "Translates held-out expert videos with V2T-ICON (N references and N = 0) and the\n"
            "kNN baseline, and reports xyz and gripper errors per task and embodiment.");
  f.String("model", &o.model_dir, "model directory with model.json + model.safetensors (required)");
  f.String("store", &o.store_dir, "reference store (required)");
  f.String("datasets", &datasets, "comma-separated held-out dataset directories (required)");
  f.String("tasks", &tasks, "only these tasks (comma-separated; default all)");
  f.Int("refs", &o.num_refs, "references per frame (N)");
  f.Int("overlap", &o.overlap, "frames shared by consecutive model windows");
  f.Int("threads", &o.threads, "episodes evaluated in parallel");
  f.Int("query-morph", &o.query_morph,
        "grow (> 0) or shrink (< 0) the arm in the query frames by this many pixels before "
        "encoding (a diagnostic of the embodiment gap)");
  f.String("segmenter", &o.segmenter_dir,
           "cut the queries out of the episodes' full-scene frames with this learned segmenter\n"
           "      instead of reading the simulator's masks");
  f.String("report", &report, "also write the figures as JSON to this file");
  f.Bool("quiet", &quiet, "no progress bar");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = Required(o.model_dir, "--model", "a model directory"); !st.ok())
    return Fail(st);
  if (absl::Status st = Required(o.store_dir, "--store", "a store directory"); !st.ok())
    return Fail(st);
  if (absl::Status st = Required(datasets, "--datasets", "a dataset directory"); !st.ok())
    return Fail(st);
  if (o.num_refs < 0 || o.num_refs > 32)
    return Fail(absl::InvalidArgumentError("--refs: must be within 0..32"));
  if (o.overlap < 0 || o.overlap > 1000)
    return Fail(absl::InvalidArgumentError("--overlap: must be within 0..1000"));
  if (o.threads < 1 || o.threads > 64)
    return Fail(absl::InvalidArgumentError("--threads: must be within 1..64"));
  if (o.query_morph < -16 || o.query_morph > 16)
    return Fail(absl::InvalidArgumentError("--query-morph: must be within -16..16"));
  o.datasets = SplitList(datasets);
  o.tasks = SplitList(tasks);
  o.report_json = report;
  o.progress = !quiet;
  auto md = RunEvalTranslation(o);
  if (!md.ok()) return Fail(md.status());
  std::fputs(md->c_str(), stdout);
  return 0;
}

int EvalSegmentationCommand(int argc, char** argv) {
  EvalSegmentationOptions o;
  std::string tasks, embodiments, gl = "osmesa";
  int64_t seed_start = int64_t(o.seed_start);
  bool quiet = false;
  FlagSet f("vicx eval-segmentation",
            "Renders held-out expert rollouts, degrades each kept frame as a plan profile does,\n"
            "and reports the mask IoU of the learned arm segmenter, a colour key on the arm's\n"
            "colours and background difference (against the robot-free scene at reset), per\n"
            "task and arm, with each one's median time per frame on one thread.");
  f.String("segmenter", &o.segmenter_dir, "learned segmenter directory (required)");
  f.String("tasks", &tasks, "comma-separated tasks (empty: every task scene)");
  f.String("embodiments", &embodiments, "comma-separated arms (empty: canonical, industrial)");
  f.Int("seed-start", &seed_start, "first rollout seed (held out: 100000 and up)");
  f.Int("seeds", &o.seeds, "rollouts per task and arm");
  f.Int("frame-stride", &o.frame_stride, "segment every n-th frame");
  f.String("profile", &o.profile, "degradation profile of the frames: clean or generative");
  f.Int("background-threshold", &o.background_threshold,
        "background difference: max channel difference that still counts as scene");
  f.String("scene-dir", &o.scene_dir, "Meta-World's scene files (then the arm is metaworld)");
  f.String("gl", &gl, "offscreen GL backend: osmesa or egl");
  f.String("report", &o.report_json, "also write the figures as JSON to this file");
  f.String("examples", &o.examples_dir,
           "write each (arm, task)'s first frame, its true mask and each method's mask here");
  f.Bool("quiet", &quiet, "no progress bar");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = Required(o.segmenter_dir, "--segmenter", "a segmenter directory"); !st.ok())
    return Fail(st);
  if (seed_start < 0) return Fail(absl::InvalidArgumentError("--seed-start: must be >= 0"));
  o.seed_start = uint64_t(seed_start);
  o.tasks = SplitList(tasks);
  o.embodiments = SplitList(embodiments);
  auto backend = sim::ParseGlBackend(gl);
  if (!backend.ok())
    return Fail(absl::InvalidArgumentError("--gl: " + std::string(backend.status().message())));
  o.render.backend = *backend;
  o.progress = !quiet;
  SetMathThreads(1);
  auto md = RunEvalSegmentation(o);
  if (!md.ok()) return Fail(md.status());
  std::fputs(md->c_str(), stdout);
  return 0;
}

int CalibrateSegmenterCommand(int argc, char** argv) {
  CalibrateSegmenterOptions o;
  std::string datasets, thresholds;
  FlagSet f("vicx calibrate-segmenter",
            "Chooses the learned segmenter's logit threshold on validation videos: the one whose\n"
            "cut-out frames the model translates best (V2T-ICON N=5, median xyz error), written\n"
            "to the segmenter's calibration.json.");
  f.String("segmenter", &o.segmenter_dir, "learned segmenter directory (required)");
  f.String("model", &o.model_dir, "V2T-ICON model directory (required)");
  f.String("store", &o.store_dir, "reference store (required)");
  f.String("datasets", &datasets,
           "comma-separated validation datasets with full-scene frames (required)");
  f.String("thresholds", &thresholds, "comma-separated candidate logit thresholds");
  f.Int("threads", &o.threads, "episodes evaluated in parallel");
  f.Bool("dry-run", &o.dry_run, "print the table, write nothing");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  for (auto [v, flag, what] : {std::tuple{&o.segmenter_dir, "--segmenter", "a segmenter directory"},
                               std::tuple{&o.model_dir, "--model", "a model directory"},
                               std::tuple{&o.store_dir, "--store", "a store directory"},
                               std::tuple{&datasets, "--datasets", "a validation dataset"}}) {
    if (absl::Status st = Required(*v, flag, what); !st.ok()) return Fail(st);
  }
  o.datasets = SplitList(datasets);
  if (!thresholds.empty()) {
    o.thresholds.clear();
    for (const std::string& t : SplitList(thresholds)) {
      double v = 0;
      if (!absl::SimpleAtod(t, &v))
        return Fail(absl::InvalidArgumentError("--thresholds: '" + t + "' is not a number"));
      o.thresholds.push_back(v);
    }
  }
  if (o.threads < 1 || o.threads > 64)
    return Fail(absl::InvalidArgumentError("--threads: must be within 1..64"));
  auto md = RunCalibrateSegmenter(o);
  if (!md.ok()) return Fail(md.status());
  std::fputs(md->c_str(), stdout);
  return 0;
}

int CalibrateGateCommand(int argc, char** argv) {
  CalibrateGateOptions o;
  FlagSet f("vicx calibrate-gate",
            "Measures how similar validation frames of the model's training embodiment are to\n"
            "their references, and writes the model's context gate (calibration.json) from two\n"
            "percentiles of it: see docs/v2t-icon-model.md.");
  CalibrateFlags common(&f, &o, "the gate",
                        "held-out episodes of the training tasks and embodiment");
  f.Double("full-percentile", &o.full_percentile,
           "similarity percentile at and above which the network's output is kept whole");
  f.Double("zero-percentile", &o.zero_percentile,
           "similarity percentile at and below which the references' mean state is used");
  f.Int("rerank-candidates", &o.rerank_candidates,
        "frames at or below the zero-output similarity get the references, among this many "
        "nearest, whose silhouettes overlap theirs best (0: their nearest)");
  f.Double("rerank-spill-weight", &o.rerank_spill_weight,
           "the re-ranking subtracts this many times the share of the frame's silhouette lying "
           "beyond a candidate's from the overlap (0: the overlap alone)");
  f.Int("rerank-mask-grow", &o.rerank_mask_grow,
        "re-rank on the store's arm masks, a candidate grown by this many mask cells for the "
        "spill (0: on the patch grids)");
  f.Bool("agreement", &o.agreement,
         "also check the network against its references: by the distance between its hand and "
         "their mean (--no-agreement: similarity alone)");
  f.Double("full-distance-percentile", &o.full_distance_percentile,
           "distance percentile at and below which the network's output is kept whole");
  f.Double("zero-distance-percentile", &o.zero_distance_percentile,
           "distance percentile at and beyond which the references' mean state is used");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = common.Apply(); !st.ok()) return Fail(st);
  auto c = CalibrateGate(o);
  if (!c.ok()) return Fail(c.status());
  std::printf(
      "context gate: zero_similarity %.5f (p%g), full_similarity %.5f (p%g), re-ranking %d "
      "candidates (spill weight %g, mask grow %d); median %.5f over %lld frames%s\n",
      c->gate.zero_similarity, o.zero_percentile, c->gate.full_similarity, o.full_percentile,
      c->gate.rerank_candidates, c->gate.rerank_spill_weight, c->gate.rerank_mask_grow,
      c->median_similarity, (long long)c->frames, common.Outcome());
  std::printf(
      "agreement: full_distance %.1f mm (p%g), zero_distance %.1f mm (p%g)%s; median %.1f mm\n",
      1000 * c->gate.full_distance_m, o.full_distance_percentile, 1000 * c->gate.zero_distance_m,
      o.zero_distance_percentile, o.agreement ? "" : " (not checked)", 1000 * c->median_distance_m);
  return 0;
}

int CalibrateAgreementCommand(int argc, char** argv) {
  CalibrateAgreementOptions o;
  FlagSet f("vicx calibrate-agreement",
            "Measures, over validation videos, the median distance between the network's hand and\n"
            "its references' mean in every model window, and writes the model's window agreement\n"
            "check (calibration.json): windows beyond the limit get their references' mean state.\n"
            "See docs/v2t-icon-model.md.");
  CalibrateFlags common(&f, &o, "the check", "held-out episodes of the arms the model serves");
  f.Double("percentile", &o.percentile, "percentile of the windows' medians the limit starts from");
  f.Double("margin", &o.margin, "the limit is that percentile times 1 + margin");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = common.Apply(); !st.ok()) return Fail(st);
  auto c = CalibrateAgreement(o);
  if (!c.ok()) return Fail(c.status());
  for (const DatasetWindows& d : c->datasets) {
    std::printf(
        "%s: %lld windows, median distance per window: median %.1f mm, p99 %.1f, max %.1f\n",
        d.dataset.c_str(), (long long)d.windows, 1000 * d.median_m, 1000 * d.p99_m, 1000 * d.max_m);
  }
  std::printf("window agreement: max_median %.1f mm (p%g x %g)%s\n", 1000 * c->check.max_median_m,
              o.percentile, 1 + o.margin, common.Outcome());
  return 0;
}

namespace {

void PrintGripperScore(const char* what, const GripperScore& s) {
  std::printf(
      "%s %s: %lld frames (%lld without a hand found), mean abs %.4f, open/closed "
      "agreement %.2f%%\n",
      what, s.datasets.c_str(), (long long)s.frames, (long long)s.skipped, s.mean_abs,
      100.0 * s.decision_agreement);
}

}  // namespace

int FitGripperCommand(int argc, char** argv) {
  FitGripperOptions o;
  std::string datasets, val;
  int64_t seed = 0;
  double jitter_mm = o.jitter_m * 1000;
  bool dry_run = false, quiet = false;
  FlagSet f("vicx fit-gripper",
            "Fits the model's gripper head, which reads the gripper opening from the arm mask\n"
            "around the translated hand, on recorded episodes of the model's camera, and writes\n"
            "it into calibration.json: see docs/v2t-icon-model.md.");
  f.String("model", &o.model_dir,
           "model directory whose calibration.json gets the head (required)");
  f.String("datasets", &datasets,
           "comma-separated datasets to fit on, e.g. the training dataset and gripper-sweep "
           "episodes (required)");
  f.String("val", &val, "comma-separated datasets to report the head's accuracy on");
  f.Int("stride", &o.stride, "use every stride-th frame of each episode");
  f.Double("jitter-mm", &jitter_mm,
           "crop centres are the true hand moved by up to this much per axis (mm)");
  f.Double("ridge", &o.ridge, "L2 penalty of the ridge regression");
  f.Int("seed", &seed, "seed of the jitter");
  f.Bool("dry-run", &dry_run, "print the fit, leave calibration.json as it is");
  f.Bool("quiet", &quiet, "no progress bar");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  for (const auto& [value, flag, what] : {std::tuple{&o.model_dir, "--model", "a model directory"},
                                          {&datasets, "--datasets", "a dataset directory"}}) {
    if (absl::Status st = Required(*value, flag, what); !st.ok()) return Fail(st);
  }
  if (seed < 0) return Fail(absl::InvalidArgumentError("--seed: must be >= 0"));
  o.datasets = SplitList(datasets);
  o.val_datasets = SplitList(val);
  o.jitter_m = jitter_mm / 1000;
  o.seed = uint64_t(seed);
  o.write = !dry_run;
  o.progress = !quiet;
  auto fit = FitGripper(o);
  if (!fit.ok()) return Fail(fit.status());
  PrintGripperScore("fit", fit->fit);
  for (const GripperScore& s : fit->val) PrintGripperScore("val", s);
  std::printf("gripper head: %dx%d crop, bias %.4f; %s\n", fit->head.crop_width,
              fit->head.crop_height, fit->head.bias,
              dry_run ? "dry run: calibration.json unchanged" : "calibration.json written");
  return 0;
}

namespace {

int ModelUpgrade(int argc, char** argv) {
  UpgradeModelOptions o;
  FlagSet f("vicx model upgrade",
            "Converts a model directory whose model.json still holds the context gate and the\n"
            "gripper head into model.json + calibration.json (the head's weights in safetensors);\n"
            "the weights and the model id do not change. Already current: nothing is written.");
  f.String("model", &o.model_dir, "model directory (required)");
  f.String("store", &o.store_dir,
           "the store the model's context gate was calibrated on (required with a gate)");
  if (int rc = ParseOrExit(f, argc, argv); rc >= 0) return rc;
  if (absl::Status st = Required(o.model_dir, "--model", "a model directory"); !st.ok())
    return Fail(st);
  auto r = UpgradeModel(o);
  if (!r.ok()) return Fail(r.status());
  if (!r->converted) {
    std::printf("model %s: already current (model id %s)\n", o.model_dir.c_str(),
                r->model_id.c_str());
  } else {
    const std::string moved = r->gate && r->gripper_head ? "context gate and gripper head"
                              : r->gate                  ? "context gate"
                                                         : "gripper head";
    std::printf("model %s: moved its %s into calibration.json (model id %s)\n", o.model_dir.c_str(),
                moved.c_str(), r->model_id.c_str());
  }
  return 0;
}

}  // namespace

int ModelCommand(int argc, char** argv) {
  if (argc >= 1 && std::string(argv[0]) == "upgrade") return ModelUpgrade(argc - 1, argv + 1);
  return Fail(absl::InvalidArgumentError("model: the only sub-verb is `vicx model upgrade`"));
}

}  // namespace vicx
