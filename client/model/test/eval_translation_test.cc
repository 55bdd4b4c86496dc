// `vicx eval-translation` end to end on a real, tiny dataset, a store built from it and a tiny
// random model: the report's tables and JSON, its errors, and the CLI.
#include "client/model/eval_translation.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>
#include <set>

#include <nlohmann/json.hpp>

#include "absl/strings/str_format.h"
#include "client/data/collect.h"
#include "core/base/file_util.h"
#include "core/base/safetensors.h"
#include "core/base/sha256.h"
#include "core/calibration/calibration.h"
#include "core/data/dataset.h"
#include "core/data/store.h"
#include "core/data/store_builder.h"
#include "core/encoders/arm_mask.h"
#include "core/encoders/encoder.h"
#include "core/segmenter/arm_segmenter.h"
#include "core/testing/arm_segmenter_test_util.h"
#include "core/testing/test_tmp.h"
#include "core/testing/v2t_test_util.h"
#include "core/translator/translator.h"
#include "core/v2t/model.h"

namespace vicx {
namespace {

using nlohmann::json;

// A tiny V2T-ICON with random weights for `store`'s encoder and layout.
absl::Status WriteTinyModel(const std::string& dir, const ReferenceStore& store,
                            const std::string& encoder_id, uint32_t seed = 1) {
  auto enc = MakeEncoderFor(store.encoder_id());
  if (!enc.ok()) return enc.status();
  v2t::ModelMeta m;
  m.arch.hidden = 16;
  m.arch.heads = 2;
  m.arch.ref_layers = 1;
  m.arch.temp_layers = 1;
  m.arch.rounds = 2;
  m.arch.mlp_ratio = 2;
  m.arch.window = 25;
  m.arch.max_refs = 5;
  m.arch.image_dim = store.image_dim();
  m.encoder_id = encoder_id;
  m.layout = {(*enc)->grid_h(), (*enc)->grid_w(), (*enc)->patch_dim(), (*enc)->global_dim()};
  m.bounds = store.bounds();
  m.training_json = R"({"preset":"test"})";
  m.git_revision = "test";
  return testing::WriteModelDir(dir, m, testing::RandomTensors(m.arch, seed));
}

// One dataset (a training task and an unseen one, one short episode each), its store and a
// model, made once per process.
struct World {
  std::string root, dataset, store, model;
  DatasetManifest manifest;
};

const World& SharedWorld() {
  static const World* world = [] {
    auto* w = new World;
    const char* base = std::getenv("VICX_TEST_TMP");
    w->root = JoinPath(base ? base : "/tmp/vicx-test",
                       "EvalTranslationShared-" + std::to_string(::getpid()));
    EXPECT_TRUE(RemoveAll(w->root).ok());
    EXPECT_TRUE(MakeDirs(w->root).ok());
    w->dataset = JoinPath(w->root, "dataset");
    CollectOptions co;
    co.out_dir = w->dataset;
    co.tasks = {{"reach", 1}, {"drawer-close", 1}};
    co.seed_start = 100;
    co.width = co.height = 64;
    co.progress = false;
    auto sum = RunCollect(co);
    EXPECT_TRUE(sum.ok()) << sum.status();
    auto man = ReadManifest(w->dataset);
    EXPECT_TRUE(man.ok()) << man.status();
    if (man.ok()) w->manifest = *man;
    w->store = JoinPath(w->root, "store");
    StoreBuildOptions so;
    so.include_failures = true;
    so.progress = false;
    so.arm_mask_size = 64;  // a pixel a cell of these frames
    EXPECT_TRUE(BuildStore(w->dataset, w->store, so).ok());
    auto store = ReferenceStore::Open(w->store);
    EXPECT_TRUE(store.ok()) << store.status();
    w->model = JoinPath(w->root, "model");
    if (store.ok()) {
      EXPECT_TRUE(WriteTinyModel(w->model, **store, (*store)->encoder_id()).ok());
    }
    return w;
  }();
  return *world;
}

EvalTranslationOptions Options(const World& w) {
  EvalTranslationOptions o;
  o.model_dir = w.model;
  o.store_dir = w.store;
  o.datasets = {w.dataset};
  o.progress = false;
  return o;
}

bool Has(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

TEST(EvalTranslation, ReportsEveryMethodPerTaskAndGroup) {
  const World& w = SharedWorld();
  ASSERT_FALSE(::testing::Test::HasFailure());
  ASSERT_EQ(w.manifest.frames_per_task.size(), 2u);
  const std::string dir = testing::ScratchDir();
  EvalTranslationOptions o = Options(w);
  o.report_json = JoinPath(dir, "report.json");
  auto md = RunEvalTranslation(o);
  ASSERT_TRUE(md.ok()) << md.status();
  for (const char* s : {"V2T-ICON N=5", "V2T-ICON N=0", "kNN top-5", "### canonical query videos",
                        "| reach (training task) | ", "| drawer-close | ", "| *unseen tasks* | ",
                        "| *training tasks (new seeds)* | ", "| *all* | "}) {
    EXPECT_TRUE(Has(*md, s)) << s << "\n" << *md;
  }
  auto text = ReadFile(o.report_json);
  ASSERT_TRUE(text.ok()) << text.status();
  const json report = json::parse(*text);
  EXPECT_EQ(report["refs"], 5);
  EXPECT_EQ(report["overlap"], 5);
  EXPECT_EQ(report["model"], w.model);
  const int64_t reach = w.manifest.frames_per_task.at("reach");
  const int64_t close = w.manifest.frames_per_task.at("drawer-close");
  ASSERT_EQ(reach + close, w.manifest.total_frames);
  int groups = 0, tasks = 0;
  std::set<std::string> methods;
  for (const json& g : report["groups"]) {
    EXPECT_EQ(g["embodiment"], "canonical");
    methods.insert(g["method"].get<std::string>());
    for (const char* k : {"xyz_mean_mm", "xyz_median_mm", "xyz_p95_mm", "gripper_mean_abs",
                          "xyz_along_sight_median_mm", "xyz_across_sight_median_mm"}) {
      ASSERT_TRUE(g[k].is_number()) << g.dump();
      EXPECT_TRUE(std::isfinite(g[k].get<double>())) << g.dump();
      EXPECT_GE(g[k].get<double>(), 0.0) << g.dump();
    }
    EXPECT_LE(g["xyz_median_mm"].get<double>(), g["xyz_p95_mm"].get<double>());
    // Each part of a frame's error is at most the whole error, so its median is at most the
    // error's median (with 1e-9 for rounding of the split).
    EXPECT_LE(g["xyz_along_sight_median_mm"].get<double>(),
              g["xyz_median_mm"].get<double>() + 1e-9);
    EXPECT_LE(g["xyz_across_sight_median_mm"].get<double>(),
              g["xyz_median_mm"].get<double>() + 1e-9);
    const int64_t frames = g["frames"].get<int64_t>();
    if (g.contains("group")) {
      ++groups;
      const std::string name = g["group"];
      EXPECT_EQ(frames, name == "all"            ? w.manifest.total_frames
                        : name == "unseen tasks" ? close
                                                 : reach)
          << name;
    } else {
      ++tasks;
      EXPECT_EQ(frames, w.manifest.frames_per_task.at(g["task"].get<std::string>()));
    }
  }
  EXPECT_EQ(groups, 3 * 3);
  EXPECT_EQ(tasks, 3 * 2);
  EXPECT_EQ(methods, (std::set<std::string>{"V2T-ICON N=5", "V2T-ICON N=0", "kNN top-5"}));
  // No gate in the model: no ungated row; the context figures are there per task and group.
  EXPECT_FALSE(Has(*md, "no context gate")) << *md;
  EXPECT_TRUE(Has(*md, "reference similarity median")) << *md;
  EXPECT_EQ(report["context"].size(), 2u + 2u);
  for (const json& c : report["context"]) {
    EXPECT_GT(c["ref_similarity_median"].get<double>(), 0.0) << c.dump();
    EXPECT_LE(c["ref_similarity_median"].get<double>(), 1.0 + 1e-6) << c.dump();
    EXPECT_GE(c["correction_p95_mm"].get<double>(), c["correction_median_mm"].get<double>());
  }

  // Fewer references and one task: the names follow N, the other task and its group go.
  o.num_refs = 2;
  o.tasks = {"reach"};
  o.threads = 1;
  o.report_json.clear();
  md = RunEvalTranslation(o);
  ASSERT_TRUE(md.ok()) << md.status();
  EXPECT_TRUE(Has(*md, "V2T-ICON N=2")) << *md;
  EXPECT_TRUE(Has(*md, "kNN top-2")) << *md;
  EXPECT_FALSE(Has(*md, "drawer-close")) << *md;
  EXPECT_FALSE(Has(*md, "*unseen tasks*")) << *md;
}

TEST(EvalTranslation, Errors) {
  const World& w = SharedWorld();
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string dir = testing::ScratchDir();
  EvalTranslationOptions o = Options(w);
  o.datasets = {JoinPath(dir, "no-such-dataset")};
  auto st = RunEvalTranslation(o).status();
  EXPECT_FALSE(st.ok());
  EXPECT_TRUE(Has(std::string(st.message()), "no-such-dataset")) << st;

  o = Options(w);
  o.datasets.clear();
  st = RunEvalTranslation(o).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(Has(std::string(st.message()), "--datasets")) << st;

  o = Options(w);
  o.tasks = {"reach", "basketball"};
  st = RunEvalTranslation(o).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(Has(std::string(st.message()), "--tasks")) << st;
  EXPECT_TRUE(Has(std::string(st.message()), "basketball")) << st;

  for (int refs : {0, 6}) {
    o = Options(w);
    o.num_refs = refs;
    st = RunEvalTranslation(o).status();
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << refs;
    EXPECT_TRUE(Has(std::string(st.message()), "--refs")) << st;
  }

  // A model trained on another encoder's features.
  auto store = ReferenceStore::Open(w.store);
  ASSERT_TRUE(store.ok());
  const std::string other = JoinPath(dir, "other-model");
  ASSERT_TRUE(WriteTinyModel(other, **store, "silhouette/v0[old]{}").ok());
  o = Options(w);
  o.model_dir = other;
  st = RunEvalTranslation(o).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition) << st;
  EXPECT_TRUE(Has(std::string(st.message()), "silhouette/v0[old]{}")) << st;

  o = Options(w);
  o.store_dir = JoinPath(dir, "no-such-store");
  EXPECT_FALSE(RunEvalTranslation(o).ok());
}

// Runs the real `vicx` binary; returns its exit code, with stdout and stderr in the strings.
// `base` followed by `extra`: a command line with a few more flags.
std::vector<std::string> Concat(std::vector<std::string> base,
                                const std::vector<std::string>& extra) {
  base.insert(base.end(), extra.begin(), extra.end());
  return base;
}

int RunVicx(const std::vector<std::string>& args, const std::string& dir, std::string* out,
            std::string* err) {
  const std::string out_path = JoinPath(dir, "stdout"), err_path = JoinPath(dir, "stderr");
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int o = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (o < 0 || e < 0) ::_exit(126);
    ::dup2(o, 1);
    ::dup2(e, 2);
    std::vector<char*> argv = {const_cast<char*>(VICX_BIN)};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  *out = ReadFile(out_path).value_or("");
  *err = ReadFile(err_path).value_or("");
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(EvalTranslation, CommandLine) {
  const World& w = SharedWorld();
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string dir = testing::ScratchDir();
  std::string out, err;
  const std::vector<std::string> base = {"eval-translation", "--model", w.model,
                                         "--store",          w.store,   "--datasets",
                                         w.dataset,          "--quiet"};
  auto with = [&](const std::vector<std::string>& extra) { return Concat(base, extra); };
  EXPECT_EQ(RunVicx(with({"--refs", "99"}), dir, &out, &err), 2) << err;
  EXPECT_TRUE(Has(err, "--refs")) << err;
  EXPECT_EQ(RunVicx(with({"--refs", "6"}), dir, &out, &err), 2) << err;  // above max_refs
  EXPECT_TRUE(Has(err, "--refs")) << err;
  EXPECT_EQ(RunVicx({"eval-translation", "--store", w.store}, dir, &out, &err), 2);
  EXPECT_TRUE(Has(err, "--model")) << err;
  EXPECT_EQ(RunVicx(with({"--query-morph", "17"}), dir, &out, &err), 2);
  EXPECT_TRUE(Has(err, "--query-morph")) << err;
  // Thinner query arms are further from the pool's frames (which are the queries themselves).
  const std::string plain = JoinPath(dir, "plain.json"), thin = JoinPath(dir, "thin.json");
  ASSERT_EQ(RunVicx(with({"--report", plain}), dir, &out, &err), 0) << err;
  ASSERT_EQ(RunVicx(with({"--report", thin, "--query-morph", "-2"}), dir, &out, &err), 0) << err;
  const json a = json::parse(*ReadFile(plain)), b = json::parse(*ReadFile(thin));
  EXPECT_GT(a["context"][0]["ref_similarity_median"].get<double>(),
            b["context"][0]["ref_similarity_median"].get<double>());

  const std::string report = JoinPath(dir, "report.json");
  ASSERT_EQ(RunVicx(with({"--refs", "3", "--report", report}), dir, &out, &err), 0) << err;
  EXPECT_TRUE(Has(out, "V2T-ICON N=3")) << out;
  EXPECT_TRUE(Has(out, "kNN top-3")) << out;
  auto text = ReadFile(report);
  ASSERT_TRUE(text.ok());
  EXPECT_EQ(json::parse(*text)["refs"], 3);
}

// A copy of the shared model under `dir`, for tools that write its calibration.
std::string CopyModel(const World& w, const std::string& dir) {
  const std::string model = JoinPath(dir, "model");
  EXPECT_TRUE(MakeDirs(model).ok());
  for (const char* f : {"model.json", "model.safetensors"}) {
    auto bytes = ReadFile(JoinPath(w.model, f));
    EXPECT_TRUE(bytes.ok()) << bytes.status();
    EXPECT_TRUE(WriteFileAtomic(JoinPath(model, f), bytes.value_or("")).ok());
  }
  return model;
}

TEST(EvalTranslation, CalibrateGateWritesTheGateAndTheReportShowsBothOutputs) {
  const World& w = SharedWorld();
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string dir = testing::ScratchDir();
  const std::string model = CopyModel(w, dir);
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string model_json = *ReadFile(JoinPath(model, "model.json"));
  const std::string json_path = JoinPath(model, "calibration.json");
  auto gate = [&] { return calib::ReadCalibration(model)->gate; };
  std::string out, err;
  const std::vector<std::string> base = {"calibrate-gate", "--model",    model,     "--store",
                                         w.store,          "--datasets", w.dataset, "--quiet"};
  auto with = [&](const std::vector<std::string>& extra) { return Concat(base, extra); };
  ASSERT_EQ(RunVicx(with({"--dry-run"}), dir, &out, &err), 0) << err;
  EXPECT_TRUE(Has(out, "dry run")) << out;
  EXPECT_FALSE(PathExists(json_path));
  EXPECT_EQ(RunVicx(with({"--zero-percentile", "10", "--full-percentile", "5"}), dir, &out, &err),
            2);
  EXPECT_TRUE(Has(err, "--zero-percentile")) << err;
  EXPECT_EQ(
      RunVicx(with({"--full-distance-percentile", "99.9", "--zero-distance-percentile", "99"}), dir,
              &out, &err),
      2);
  EXPECT_TRUE(Has(err, "--full-distance-percentile")) << err;
  EXPECT_EQ(RunVicx(with({"--refs", "6"}), dir, &out, &err), 2);
  EXPECT_TRUE(Has(err, "--refs")) << err;
  EXPECT_EQ(RunVicx({"calibrate-gate", "--model", model, "--store", w.store}, dir, &out, &err), 2);
  EXPECT_TRUE(Has(err, "--datasets")) << err;
  EXPECT_FALSE(PathExists(json_path));  // nothing written by a refused call

  ASSERT_EQ(RunVicx(base, dir, &out, &err), 0) << err;
  EXPECT_TRUE(Has(out, "calibration.json written")) << out;
  auto c = calib::ReadCalibration(model);
  ASSERT_TRUE(c.ok()) << c.status();
  ASSERT_TRUE(c->gate.enabled);
  EXPECT_LT(c->gate.zero_similarity, c->gate.full_similarity);
  EXPECT_LE(c->gate.full_similarity, 1.0);
  // The network checked against its references by default, from the same frames.
  EXPECT_TRUE(calib::ChecksAgreement(c->gate));
  EXPECT_LT(c->gate.full_distance_m, c->gate.zero_distance_m);
  EXPECT_TRUE(Has(out, "agreement: full_distance")) << out;
  EXPECT_TRUE(Has(c->gate.calibration, w.dataset)) << c->gate.calibration;
  EXPECT_TRUE(Has(c->gate.calibration, "distance")) << c->gate.calibration;
  // It records the store it was calibrated on; the network is as it was.
  auto store = ReferenceStore::Open(w.store);
  ASSERT_TRUE(store.ok());
  EXPECT_EQ(c->store_id, (*store)->id());
  EXPECT_EQ(c->store_mask_width, (*store)->mask_width());
  EXPECT_EQ(*ReadFile(JoinPath(model, "model.json")), model_json);

  // The gated model's report has the network's own output beside the gated one.
  EvalTranslationOptions o = Options(w);
  o.model_dir = model;
  auto md = RunEvalTranslation(o);
  ASSERT_TRUE(md.ok()) << md.status();
  EXPECT_TRUE(Has(*md, "V2T-ICON N=5, no context gate")) << *md;
  EXPECT_TRUE(Has(*md, "| **V2T-ICON N=5** |")) << *md;
  // The gate re-ranks by default, and the report then has the re-ranked references' mean too.
  EXPECT_EQ(c->gate.rerank_candidates, 200);
  EXPECT_EQ(c->gate.rerank_spill_weight, 0.35);
  EXPECT_EQ(c->gate.rerank_mask_grow, 6);  // on the store's arm masks
  EXPECT_TRUE(Has(*md, "kNN top-5 of the gate's re-ranked references")) << *md;
  for (const char* bad : {"-1", "65", "x"}) {
    EXPECT_EQ(RunVicx(with({"--rerank-mask-grow", bad}), dir, &out, &err), 2) << bad;
    EXPECT_TRUE(Has(err, "--rerank-mask-grow")) << err;
  }
  // Over a store without arm masks the default is refused, naming the flag; 0 re-ranks on the
  // patch grids.
  const std::string bare = JoinPath(dir, "store-no-masks");
  ASSERT_EQ(RunVicx({"index", "build", "--dataset", w.dataset, "--out", bare, "--arm-mask-size",
                     "0", "--include-failures", "--quiet"},
                    dir, &out, &err),
            0)
      << err;
  std::vector<std::string> on_bare = base;
  on_bare[4] = bare;
  EXPECT_EQ(RunVicx(on_bare, dir, &out, &err), 2);
  EXPECT_TRUE(Has(err, "--rerank-mask-grow: the store keeps no arm masks")) << err;
  ASSERT_EQ(RunVicx(Concat(on_bare, {"--rerank-mask-grow", "0"}), dir, &out, &err), 0) << err;
  EXPECT_EQ(gate().rerank_mask_grow, 0);
  EXPECT_EQ(RunVicx(with({"--rerank-candidates", "1025"}), dir, &out, &err), 2);
  EXPECT_TRUE(Has(err, "--rerank-candidates")) << err;
  for (const char* bad : {"-0.1", "11", "nan"}) {
    EXPECT_EQ(RunVicx(with({"--rerank-spill-weight", bad}), dir, &out, &err), 2) << bad;
    EXPECT_TRUE(Has(err, "--rerank-spill-weight")) << err;
  }
  ASSERT_EQ(RunVicx(with({"--rerank-spill-weight", "0"}), dir, &out, &err), 0) << err;
  EXPECT_EQ(gate().rerank_spill_weight, 0.0);
  ASSERT_EQ(RunVicx(with({"--rerank-candidates", "0"}), dir, &out, &err), 0) << err;
  EXPECT_EQ(gate().rerank_candidates, 0);
  EXPECT_EQ(gate().rerank_spill_weight, 0.0);  // nothing to weigh
  EXPECT_EQ(gate().rerank_mask_grow, 0);
  md = RunEvalTranslation(o);
  ASSERT_TRUE(md.ok()) << md.status();
  EXPECT_FALSE(Has(*md, "re-ranked references")) << *md;
  ASSERT_EQ(RunVicx(with({"--no-agreement"}), dir, &out, &err), 0) << err;
  EXPECT_FALSE(calib::ChecksAgreement(gate()));
  EXPECT_TRUE(Has(out, "(not checked)")) << out;
  // The calibrated model loads with the store it was calibrated on.
  EXPECT_TRUE(LoadTranslator(model, w.store).ok());
}

// calibrate-agreement: the limit is the validation windows' largest median times 1 + margin, so
// the check it writes leaves those very videos as the network translated them; a tight one
// (percentile 50, no margin) hands some windows to their references.
TEST(EvalTranslation, CalibrateAgreementWritesAWindowCheckThatSparesItsValidationVideos) {
  const World& w = SharedWorld();
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string dir = testing::ScratchDir();
  const std::string model = CopyModel(w, dir);
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string json_path = JoinPath(model, "calibration.json");
  std::string out, err;
  const std::vector<std::string> base = {
      "calibrate-agreement", "--model", model,    "--store", w.store,
      "--datasets",          w.dataset, "--quiet"};
  auto with = [&](const std::vector<std::string>& extra) { return Concat(base, extra); };
  for (const auto& [flag, value] : {std::pair{"--percentile", "0"},
                                    {"--percentile", "101"},
                                    {"--margin", "-1"},
                                    {"--refs", "6"},
                                    {"--threads", "0"}}) {
    EXPECT_EQ(RunVicx(with({flag, value}), dir, &out, &err), 2) << flag << " " << value;
    EXPECT_TRUE(Has(err, flag)) << err;
  }
  EXPECT_EQ(RunVicx({"calibrate-agreement", "--model", model, "--store", w.store}, dir, &out, &err),
            2);
  EXPECT_TRUE(Has(err, "--datasets")) << err;
  ASSERT_EQ(RunVicx(with({"--dry-run"}), dir, &out, &err), 0) << err;
  EXPECT_TRUE(Has(out, "dry run")) << out;
  EXPECT_FALSE(PathExists(json_path));  // nothing written by a dry run or a refused call

  EvalTranslationOptions o = Options(w);
  o.model_dir = model;
  auto before = RunEvalTranslation(o);
  ASSERT_TRUE(before.ok()) << before.status();
  ASSERT_EQ(RunVicx(base, dir, &out, &err), 0) << err;
  EXPECT_TRUE(Has(out, "windows, median distance per window")) << out;
  EXPECT_TRUE(Has(out, "calibration.json written")) << out;
  auto c = calib::ReadCalibration(model);
  ASSERT_TRUE(c.ok()) << c.status();
  ASSERT_TRUE(c->window.enabled);
  EXPECT_FALSE(c->gate.enabled);
  EXPECT_GT(c->window.max_median_m, 0);
  EXPECT_TRUE(Has(c->window.calibration, w.dataset)) << c->window.calibration;
  // On the videos it was set on, the check changes nothing: the report's checked and unchecked
  // rows agree, and both are the network's figures from before.
  auto md = RunEvalTranslation(o);
  ASSERT_TRUE(md.ok()) << md.status();
  EXPECT_TRUE(Has(*md, "V2T-ICON N=5, no window check")) << *md;
  // A method's rows: from its header to the next method's.
  auto row = [](const std::string& report, const std::string& method) {
    const std::string header = "| **" + method + "** |";
    const size_t at = report.find(header);
    if (at == std::string::npos) return std::string();
    const size_t next = report.find("| **", at + header.size());
    return report.substr(at, next == std::string::npos ? std::string::npos : next - at);
  };
  EXPECT_EQ(row(*md, "V2T-ICON N=5"), row(*before, "V2T-ICON N=5")) << *md;
  // A limit below most windows' medians hands them to their references.
  ASSERT_EQ(RunVicx(with({"--percentile", "10", "--margin", "0"}), dir, &out, &err), 0) << err;
  md = RunEvalTranslation(o);
  ASSERT_TRUE(md.ok()) << md.status();
  EXPECT_NE(row(*md, "V2T-ICON N=5"), row(*before, "V2T-ICON N=5")) << *md;
  EXPECT_TRUE(LoadTranslator(model, w.store).ok());
}

// fit-gripper on real renders (reach keeps the gripper open, drawer-close closes it): the
// head it writes reads the recorded opening back from the frames at the recorded hand.
TEST(EvalTranslation, FitGripperWritesAHeadThatReadsTheOpening) {
  const World& w = SharedWorld();
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string dir = testing::ScratchDir();
  const std::string model = CopyModel(w, dir);
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string model_json = *ReadFile(JoinPath(model, "model.json"));
  const std::string json_path = JoinPath(model, "calibration.json");
  std::string out, err;
  const std::vector<std::string> base = {"fit-gripper", "--model",     model, "--datasets",
                                         w.dataset,     "--jitter-mm", "1",   "--quiet"};
  auto with = [&](const std::vector<std::string>& extra) { return Concat(base, extra); };
  for (const auto& [flag, value] :
       {std::pair{"--stride", "0"}, {"--ridge", "0"}, {"--jitter-mm", "500"}, {"--seed", "-1"}}) {
    EXPECT_EQ(RunVicx(with({flag, value}), dir, &out, &err), 2) << flag;
    EXPECT_TRUE(Has(err, flag)) << flag << ": " << err;
  }
  EXPECT_NE(RunVicx(with({"--val", "/nonexistent/dataset"}), dir, &out, &err), 0);
  EXPECT_TRUE(Has(err, "/nonexistent/dataset")) << err;
  EXPECT_EQ(RunVicx({"fit-gripper", "--model", model}, dir, &out, &err), 2);
  EXPECT_TRUE(Has(err, "--datasets")) << err;
  ASSERT_EQ(RunVicx(with({"--dry-run"}), dir, &out, &err), 0) << err;
  EXPECT_TRUE(Has(out, "dry run")) << out;
  EXPECT_FALSE(PathExists(json_path));  // nothing written by a refused or dry call

  ASSERT_EQ(RunVicx(with({"--val", w.dataset}), dir, &out, &err), 0) << err;
  EXPECT_TRUE(Has(out, "calibration.json written")) << out;
  EXPECT_TRUE(Has(out, "val " + w.dataset)) << out;
  auto c = calib::ReadCalibration(model);
  ASSERT_TRUE(c.ok()) << c.status();
  const calib::GripperHead& head = c->gripper;
  ASSERT_TRUE(head.enabled);
  EXPECT_EQ(head.image_width, 64);
  EXPECT_EQ(head.crop_width, 6);  // the 224 px geometry scaled to 64 px
  EXPECT_TRUE(Has(head.calibration, w.dataset)) << head.calibration;
  EXPECT_EQ(*ReadFile(JoinPath(model, "model.json")), model_json);
  auto loaded = LoadTranslator(model, w.store);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  auto plain = LoadTranslator(w.model, w.store);
  ASSERT_TRUE(plain.ok()) << plain.status();
  EXPECT_NE(loaded->translator->model_id(), plain->translator->model_id());

  // Frame by frame, from a wrong opening.
  int frames = 0, agree = 0, closed = 0;
  double abs_sum = 0;
  for (const EpisodeMeta& e : w.manifest.episodes) {
    auto ep = ReadEpisode(JoinPath(JoinPath(w.dataset, "episodes"), e.id));
    ASSERT_TRUE(ep.ok()) << ep.status();
    for (int i = 0; i < ep->meta.num_frames; ++i) {
      auto img = ReadPng(ep->ArmFramePath(i));
      ASSERT_TRUE(img.ok());
      const RobotState truth = ep->states[size_t(i)];
      const std::optional<double> opening =
          calib::ReadGripperOpening(head, *img, {truth[0], truth[1], truth[2]});
      const double s = opening.value_or(0.5);
      ++frames;
      abs_sum += std::fabs(s - truth[3]);
      agree += (s < 0.8) == (truth[3] < 0.8f);
      closed += truth[3] < 0.8f;
    }
  }
  EXPECT_GT(closed, frames / 4);  // both openings are there to be read
  EXPECT_LT(abs_sum / frames, 0.15) << frames << " frames";
  EXPECT_GT(double(agree) / frames, 0.9) << frames << " frames";
}

// A model directory from before calibration.json held its gate and head in model.json (the
// head's weights as JSON numbers): refused with the way out, which `vicx model upgrade` is. The
// converted directory translates as the calibration it held, under the same model id.
TEST(EvalTranslation, ModelUpgradeMovesAnOldModelsGateAndHeadOut) {
  const World& w = SharedWorld();
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string dir = testing::ScratchDir();
  const std::string model = CopyModel(w, dir);
  ASSERT_FALSE(::testing::Test::HasFailure());
  calib::Calibration c;
  c.gate = {true, 0.5, 0.75, "old", 20, 0.35, 2};
  calib::SetCalibratedStore(**ReferenceStore::Open(w.store), &c);
  c.gripper.enabled = true;
  c.gripper.image_width = c.gripper.image_height = 64;
  c.gripper.camera = {100, 0, 0, 32, 0, 100, 0, -28, 0, 0, 0, 1};
  c.gripper.crop_width = c.gripper.crop_height = 3;
  c.gripper.weights = {0.1f, -0.2f, 0.3f, 1e-7f, -0.123456789f, 2.0f, 0.5f, 0.25f, -1.0f};
  c.gripper.bias = 0.75;
  // The old layout: both sections inside model.json.
  const std::string json_path = JoinPath(model, "model.json");
  json old = json::parse(*ReadFile(json_path));
  old["context_gate"] = {{"zero_similarity", 0.5},  {"full_similarity", 0.75},
                         {"rerank_candidates", 20}, {"rerank_spill_weight", 0.35},
                         {"rerank_mask_grow", 2},   {"calibration", "old"}};
  old["gripper_head"] = {{"image_width", 64},
                         {"image_height", 64},
                         {"camera", c.gripper.camera},
                         {"search_half_width", 16},
                         {"search_above", 8},
                         {"search_below", 48},
                         {"crop_width", 3},
                         {"crop_height", 3},
                         {"foreground_threshold", 24},
                         {"weights", c.gripper.weights},
                         {"bias", 0.75}};
  ASSERT_TRUE(WriteFileAtomic(json_path, old.dump(2)).ok());
  const absl::Status refused = LoadTranslator(model, w.store).status();
  EXPECT_EQ(refused.code(), absl::StatusCode::kFailedPrecondition) << refused;
  EXPECT_TRUE(Has(std::string(refused.message()), "vicx model upgrade")) << refused;

  std::string out, err;
  EXPECT_EQ(RunVicx({"model", "upgrade", "--model", model}, dir, &out, &err), 2);
  EXPECT_TRUE(Has(err, "--store")) << err;
  EXPECT_EQ(*ReadFile(json_path), old.dump(2));  // nothing written
  ASSERT_EQ(RunVicx({"model", "upgrade", "--model", model, "--store", w.store}, dir, &out, &err), 0)
      << err;
  EXPECT_TRUE(Has(out, "moved its context gate and gripper head")) << out;
  const json now = json::parse(*ReadFile(json_path));
  EXPECT_FALSE(now.contains("context_gate"));
  EXPECT_FALSE(now.contains("gripper_head"));
  EXPECT_EQ(now["weights"], old["weights"]);  // the network is untouched
  auto read = calib::ReadCalibration(model);
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(read->gate.zero_similarity, 0.5);
  EXPECT_EQ(read->gate.rerank_mask_grow, 2);
  EXPECT_EQ(read->store_id, c.store_id);
  EXPECT_EQ(read->gripper.weights, c.gripper.weights);  // bit for bit
  auto meta = v2t::ReadModelJson(json_path);
  ASSERT_TRUE(meta.ok()) << meta.status();
  EXPECT_EQ(calib::ModelId(*meta, *read), calib::ModelId(*meta, c));
  auto loaded = LoadTranslator(model, w.store);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->translator->model_id(), calib::ModelId(*meta, c));
  // Again: nothing to do, the same id.
  ASSERT_EQ(RunVicx({"model", "upgrade", "--model", model}, dir, &out, &err), 0) << err;
  EXPECT_TRUE(Has(out, "already current (model id " + calib::ModelId(*meta, c))) << out;
}

TEST(EvalTranslation, IndexBuildWithArmMorph) {
  const World& w = SharedWorld();
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string dir = testing::ScratchDir();
  std::string out, err;
  const std::string morphed = JoinPath(dir, "morphed");
  ASSERT_EQ(RunVicx({"index", "build", "--dataset", w.dataset, "--out", morphed, "--arm-morph", "2",
                     "--include-failures", "--quiet"},
                    dir, &out, &err),
            0)
      << err;
  EXPECT_EQ(RunVicx({"index", "build", "--dataset", w.dataset, "--out", JoinPath(dir, "bad"),
                     "--arm-morph", "17", "--quiet"},
                    dir, &out, &err),
            2);
  EXPECT_TRUE(Has(err, "--arm-morph")) << err;
  for (const char* bad : {"-1", "1025"}) {
    EXPECT_EQ(RunVicx({"index", "build", "--dataset", w.dataset, "--out", JoinPath(dir, "bad"),
                       "--arm-mask-size", bad, "--quiet"},
                      dir, &out, &err),
              2);
    EXPECT_TRUE(Has(err, "--arm-mask-size")) << err;
  }
  ASSERT_EQ(RunVicx({"index", "info", "--store", morphed}, dir, &out, &err), 0) << err;
  EXPECT_TRUE(Has(out, "arm masks 224 x 224")) << out;  // the default grid
  auto a = ReferenceStore::Open(w.store);
  auto b = ReferenceStore::Open(morphed);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ((*a)->arm_morph(), 0);
  EXPECT_EQ((*b)->arm_morph(), 2);
  ASSERT_EQ((*a)->size(), (*b)->size());
  ASSERT_EQ((*a)->encoder_id(), (*b)->encoder_id());
  // Same frames and states, grown silhouettes: the features differ.
  int differing = 0;
  for (uint32_t row : {0u, 5u, 20u}) {
    const Hit h{0, row, 0};
    EXPECT_EQ((*a)->state(h), (*b)->state(h));
    std::vector<float> fa(size_t((*a)->image_dim())), fb(fa.size());
    (*a)->image_vector(h, fa.data());
    (*b)->image_vector(h, fb.data());
    differing += fa != fb;
    // The masks are of the grown silhouettes too: the default 224 x 224 over 64 px frames.
    auto ep = ReadEpisode(JoinPath(JoinPath(w.dataset, "episodes"), (*b)->episode(h).id));
    ASSERT_TRUE(ep.ok()) << ep.status();
    auto frame = ReadPng(ep->ArmFramePath(int((*b)->frame(h))));
    ASSERT_TRUE(frame.ok()) << frame.status();
    auto grown = MorphArm(*frame, 2);
    ASSERT_TRUE(grown.ok());
    const ArmMask want = *MakeArmMask(*grown, 224, 224);
    const absl::Span<const uint64_t> got = (*b)->mask(h);
    EXPECT_TRUE(std::equal(got.begin(), got.end(), want.bits.begin(), want.bits.end()));
    EXPECT_GT(*std::max_element(want.bits.begin(), want.bits.end()), 0u);  // an arm is there
  }
  EXPECT_EQ(differing, 3);
}

}  // namespace
}  // namespace vicx

namespace vicx {
namespace {

// Full-scene queries: eval-translation cuts them out with a learned segmenter, and
// calibrate-segmenter writes the candidate threshold whose cut translates best.
TEST(EvalTranslation, CalibrateSegmenterWritesTheBestCandidateThreshold) {
  const World& w = SharedWorld();
  ASSERT_FALSE(::testing::Test::HasFailure());
  const std::string dir = testing::ScratchDir();
  CollectOptions co;
  co.out_dir = JoinPath(dir, "full-scene");
  co.tasks = {{"reach", 1}};
  co.seed_start = 300;
  co.width = co.height = 64;
  co.rgb = true;
  co.progress = false;
  ASSERT_TRUE(RunCollect(co).ok());
  const std::string seg = testing::WriteArmSegmenterRandomWeights(JoinPath(dir, "seg"), 3);
  std::string out, err;
  const std::vector<std::string> base = {
      "calibrate-segmenter", "--segmenter", seg, "--model", w.model, "--store", w.store,
      "--datasets",          co.out_dir};
  EXPECT_EQ(RunVicx(Concat(base, {"--thresholds", "0,99"}), dir, &out, &err), 2);
  EXPECT_TRUE(Has(err, "--thresholds")) << err;
  EXPECT_EQ(RunVicx({"calibrate-segmenter", "--segmenter", seg}, dir, &out, &err), 2);
  EXPECT_TRUE(Has(err, "--model")) << err;
  // A dataset without full-scene frames has nothing to cut.
  EXPECT_NE(RunVicx({"calibrate-segmenter", "--segmenter", seg, "--model", w.model, "--store",
                     w.store, "--datasets", w.dataset},
                    dir, &out, &err),
            0);
  EXPECT_TRUE(Has(err, "--rgb")) << err;
  const std::string cal = JoinPath(seg, kArmSegmenterCalibrationFile);
  ASSERT_EQ(RunVicx(Concat(base, {"--thresholds", "-20,0,20", "--dry-run"}), dir, &out, &err), 0)
      << err;
  EXPECT_FALSE(PathExists(cal));
  ASSERT_EQ(RunVicx(Concat(base, {"--thresholds", "-20,0,20"}), dir, &out, &err), 0) << err;
  auto loaded = ArmSegmenter::Load(seg);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const double t = (*loaded)->logit_threshold();
  EXPECT_TRUE(t == -20 || t == 0 || t == 20) << t;
  EXPECT_TRUE(Has(out, absl::StrFormat("chosen: %g", t))) << out;
  // eval-translation reads the queries through it and says so.
  EvalTranslationOptions o = Options(w);
  o.datasets = {co.out_dir};
  o.segmenter_dir = seg;
  auto md = RunEvalTranslation(o);
  ASSERT_TRUE(md.ok()) << md.status();
  EXPECT_TRUE(Has(*md, "cut out by the learned segmenter")) << *md;
}

}  // namespace
}  // namespace vicx
