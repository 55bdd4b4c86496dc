// calibration.json and its weights file: round trips, every malformed field named, the store
// check, the model id, and the context gate's ramp.
#include "core/calibration/calibration.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/base/file_util.h"
#include "core/base/sha256.h"
#include "core/encoders/arm_mask.h"
#include "core/testing/test_tmp.h"

namespace vicx::calib {
namespace {

using nlohmann::json;

bool Contains(const absl::Status& st, const std::string& needle) {
  return std::string(st.message()).find(needle) != std::string::npos;
}

// A valid gripper head with a 3 x 2 crop.
GripperHead TinyHead() {
  GripperHead h;
  h.enabled = true;
  h.image_width = 64;
  h.image_height = 48;
  h.camera = {1.5, 0.25, -3, 32, 0, 2, 0.125, 24, 0, 0, 0.001, 1};
  h.search_half_width = 4;
  h.search_above = 0;
  h.search_below = 9;
  h.crop_width = 3;
  h.crop_height = 2;
  h.weights = {0.1f, -0.2f, 0.3f, 1e-7f, -0.123456789f, 2.0f};
  h.bias = 0.75;
  h.calibration = "drawn";
  return h;
}

Calibration Full() {
  Calibration c;
  c.gate = {true, 0.8125, 0.9375, "by hand", 200, 0.35, 6, 0.015625, 0.0625};
  c.store_id = "0123456789abcdef";
  c.store_mask_width = 224;
  c.store_mask_height = 224;
  c.window = {true, 0.109375, "by eye"};
  c.gripper = TinyHead();
  return c;
}

std::vector<std::string> TensorFiles(const std::string& dir) {
  std::vector<std::string> out;
  const std::vector<std::string> names = *ListDir(dir);
  for (const std::string& n : names) {
    if (n.rfind("calibration-", 0) == 0) out.push_back(n);
  }
  return out;
}

TEST(Calibration, AbsentIsEmptyAndAFullOneRoundTrips) {
  const std::string dir = testing::ScratchDir();
  auto none = ReadCalibration(dir);
  ASSERT_TRUE(none.ok()) << none.status();
  EXPECT_TRUE(none->empty());

  const Calibration c = Full();
  ASSERT_TRUE(WriteCalibration(dir, c).ok());
  auto r = ReadCalibration(dir);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(r->gate.enabled);
  EXPECT_EQ(r->gate.zero_similarity, 0.8125);
  EXPECT_EQ(r->gate.full_similarity, 0.9375);
  EXPECT_EQ(r->gate.calibration, "by hand");
  EXPECT_EQ(r->gate.rerank_candidates, 200);
  EXPECT_EQ(r->gate.rerank_spill_weight, 0.35);
  EXPECT_EQ(r->gate.rerank_mask_grow, 6);
  EXPECT_EQ(r->gate.full_distance_m, 0.015625);
  EXPECT_EQ(r->gate.zero_distance_m, 0.0625);
  EXPECT_EQ(r->store_id, c.store_id);
  EXPECT_EQ(r->store_mask_width, 224);
  EXPECT_EQ(r->store_mask_height, 224);
  EXPECT_TRUE(r->window.enabled);
  EXPECT_EQ(r->window.max_median_m, 0.109375);
  EXPECT_EQ(r->window.calibration, "by eye");
  const GripperHead& h = r->gripper;
  EXPECT_TRUE(h.enabled);
  EXPECT_EQ(h.image_width, 64);
  EXPECT_EQ(h.image_height, 48);
  EXPECT_EQ(h.camera, c.gripper.camera);
  EXPECT_EQ(h.crop_width, 3);
  EXPECT_EQ(h.crop_height, 2);
  EXPECT_EQ(h.search_above, 0);
  EXPECT_EQ(h.weights, c.gripper.weights);  // bit for bit, through safetensors
  EXPECT_EQ(h.bias, 0.75);
  EXPECT_EQ(h.calibration, "drawn");
  v2t::ModelMeta meta;
  meta.weights_sha256 = std::string(64, 'a');
  EXPECT_EQ(ModelId(meta, *r), ModelId(meta, c));

  // The weights are in the safetensors file calibration.json names, not in the JSON.
  const json j = json::parse(*ReadFile(JoinPath(dir, kCalibrationJson)));
  EXPECT_EQ(j["format"], kCalibrationFormat);
  EXPECT_FALSE(j["gripper_head"].contains("weights"));
  const std::string file = j["tensors"]["file"];
  EXPECT_EQ(TensorFiles(dir), std::vector<std::string>{file});

  // A gate that does not check agreement writes no distances, as before they existed; the
  // distances are part of the model id.
  Calibration similarity_only = c;
  similarity_only.gate.full_distance_m = similarity_only.gate.zero_distance_m = 0;
  ASSERT_TRUE(WriteCalibration(dir, similarity_only).ok());
  const json j2 = json::parse(*ReadFile(JoinPath(dir, kCalibrationJson)));
  EXPECT_FALSE(j2["context_gate"].contains("zero_distance_m"));
  EXPECT_EQ(ReadCalibration(dir)->gate.zero_distance_m, 0.0);
  EXPECT_NE(ModelId(meta, similarity_only), ModelId(meta, c));

  // A new head gets a new file, and the old one goes; the gate alone leaves none.
  Calibration other = c;
  other.gripper.weights[0] = 0.5f;
  ASSERT_TRUE(WriteCalibration(dir, other).ok());
  ASSERT_EQ(TensorFiles(dir).size(), 1u);
  EXPECT_NE(TensorFiles(dir)[0], file);
  other.gripper = {};
  ASSERT_TRUE(WriteCalibration(dir, other).ok());
  EXPECT_TRUE(TensorFiles(dir).empty());
  EXPECT_FALSE(ReadCalibration(dir)->gripper.enabled);
  // The window check alone needs no store record: it reads no similarity.
  Calibration window_only;
  window_only.window = c.window;
  ASSERT_TRUE(WriteCalibration(dir, window_only).ok());
  auto w = ReadCalibration(dir);
  ASSERT_TRUE(w.ok()) << w.status();
  EXPECT_FALSE(w->gate.enabled);
  EXPECT_TRUE(w->window.enabled);
  EXPECT_EQ(w->window.max_median_m, 0.109375);
  // Nothing to calibrate: no calibration.json.
  ASSERT_TRUE(WriteCalibration(dir, Calibration()).ok());
  EXPECT_FALSE(PathExists(JoinPath(dir, kCalibrationJson)));
  EXPECT_TRUE(ReadCalibration(dir)->empty());
}

TEST(Calibration, WriteRefusesInvalidCalibrationsAndLeavesNothing) {
  const std::string dir = testing::ScratchDir();
  Calibration c = Full();
  c.gate.full_similarity = c.gate.zero_similarity;
  EXPECT_TRUE(Contains(WriteCalibration(dir, c), "zero_similarity < full_similarity"));
  c = Full();
  c.gate.rerank_mask_grow = 65;
  EXPECT_TRUE(Contains(WriteCalibration(dir, c), "rerank_mask_grow 65 is outside 0..64"));
  c = Full();
  c.store_id = "";
  EXPECT_TRUE(Contains(WriteCalibration(dir, c), "store id"));
  c = Full();
  c.store_mask_height = 0;
  EXPECT_TRUE(Contains(WriteCalibration(dir, c), "is not a grid"));
  c = Full();
  c.gripper.weights.pop_back();
  EXPECT_FALSE(WriteCalibration(dir, c).ok());
  EXPECT_TRUE(ListDir(dir)->empty());
}

TEST(Calibration, ReadNamesEveryBadField) {
  const std::string dir = testing::ScratchDir();
  ASSERT_TRUE(WriteCalibration(dir, Full()).ok());
  const std::string path = JoinPath(dir, kCalibrationJson);
  const json good = json::parse(*ReadFile(path));
  struct Case {
    std::function<void(json*)> mutate;
    std::string needle;
  };
  const std::vector<Case> cases = {
      {[](json* j) { (*j)["format"] = "vicx-v2t-icon"; }, "'format'"},
      {[](json* j) { (*j)["version"] = 2; }, "unsupported calibration version 2"},
      {[](json* j) { (*j)["context_gate"] = 0.5; }, "'context_gate' is not an object"},
      {[](json* j) { (*j)["gripper_head"] = "yes"; }, "'gripper_head' is not an object"},
      {[](json* j) { (*j)["gripper_head"].erase("camera"); }, "'gripper_head.camera' is missing"},
      {[](json* j) { (*j)["gripper_head"]["crop_width"] = 0; },
       "'gripper_head.crop_width' = 0 is outside"},
      {[](json* j) { (*j)["gripper_head"]["search_below"] = 300; },
       "'gripper_head.search_below' = 300 is outside 1..256"},
      {[](json* j) { (*j)["gripper_head"]["crop_width"] = 8192; },
       "'gripper_head.crop_width' = 8192 is outside 1..256"},
      {[](json* j) { (*j)["gripper_head"]["foreground_threshold"] = 255; },
       "'gripper_head.foreground_threshold' = 255 is outside 0..254"},
      {[](json* j) { (*j)["gripper_head"]["bias"] = "1"; }, "'gripper_head.bias' is not a number"},
      {[](json* j) { (*j)["context_gate"].erase("full_similarity"); },
       "'context_gate.full_similarity' is missing"},
      {[](json* j) { (*j)["context_gate"]["zero_similarity"] = 0.95; },
       "zero_similarity < full_similarity"},
      {[](json* j) { (*j)["context_gate"]["zero_similarity"] = -2; }, "-1 <= zero_similarity"},
      {[](json* j) { (*j)["context_gate"]["calibration"] = 3; },
       "'context_gate.calibration' is not a string"},
      {[](json* j) { (*j)["context_gate"]["rerank_candidates"] = 1025; },
       "'context_gate.rerank_candidates' = 1025 is outside 0..1024"},
      {[](json* j) { (*j)["context_gate"]["rerank_candidates"] = 2.5; },
       "'context_gate.rerank_candidates' is not an integer"},
      {[](json* j) { (*j)["context_gate"]["rerank_spill_weight"] = -1; },
       "rerank_spill_weight -1 is outside 0..10"},
      {[](json* j) { (*j)["context_gate"]["rerank_spill_weight"] = "a"; },
       "'context_gate.rerank_spill_weight' is not a number"},
      {[](json* j) { (*j)["context_gate"]["rerank_mask_grow"] = 65; },
       "'context_gate.rerank_mask_grow' = 65 is outside 0..64"},
      {[](json* j) { (*j)["context_gate"]["rerank_mask_grow"] = 1.5; },
       "'context_gate.rerank_mask_grow' is not an integer"},
      {[](json* j) { (*j)["context_gate"].erase("zero_distance_m"); },
       "'context_gate.zero_distance_m' is missing"},
      {[](json* j) { (*j)["context_gate"]["full_distance_m"] = "near"; },
       "'context_gate.full_distance_m' is not a number"},
      {[](json* j) { (*j)["context_gate"]["zero_distance_m"] = 0.01; },
       "full_distance_m < zero_distance_m"},
      {[](json* j) { (*j)["window_agreement"] = 1; }, "'window_agreement' is not an object"},
      {[](json* j) { (*j)["window_agreement"].erase("max_median_m"); },
       "'window_agreement.max_median_m' is missing"},
      {[](json* j) { (*j)["window_agreement"]["max_median_m"] = 0; },
       "'window_agreement.max_median_m' is outside (0, 10] m"},
      {[](json* j) { (*j)["window_agreement"]["max_median_m"] = 11; },
       "'window_agreement.max_median_m' is outside (0, 10] m"},
      {[](json* j) { (*j)["window_agreement"]["max_median_m"] = "far"; },
       "'window_agreement.max_median_m' is not a number"},
      {[](json* j) { (*j)["window_agreement"]["calibration"] = 2; },
       "'window_agreement.calibration' is not a string"},
      {[](json* j) { j->erase("store"); }, "'store' is missing"},
      {[](json* j) { (*j)["store"]["id"] = "ABCDEF0123456789"; }, "'store.id'"},
      {[](json* j) { (*j)["store"]["arm_mask"]["width"] = 2000; }, "'store.arm_mask.width'"},
      {[](json* j) { (*j)["store"].erase("arm_mask"); }, "'store.arm_mask' is missing"},
      {[](json* j) { (*j)["store"]["arm_mask"]["height"] = 0; },
       "'store.arm_mask.width' and 'height' must both be 0"},
      {[](json* j) { j->erase("context_gate"); }, "'store' is there without a 'context_gate'"},
      {[](json* j) { j->erase("gripper_head"); }, "'tensors' is there without a 'gripper_head'"},
      {[](json* j) { j->erase("tensors"); }, "'tensors' is missing"},
      {[](json* j) { (*j)["tensors"]["file"] = "../model.safetensors"; }, "'tensors.file'"},
      {[](json* j) { (*j)["tensors"]["file"] = "model.safetensors"; }, "'tensors.file'"},
      {[](json* j) { (*j)["tensors"]["size"] = -1; }, "'tensors.size'"},
      {[](json* j) { (*j)["tensors"]["sha256"] = "xyz"; }, "'tensors.sha256'"},
      {[](json* j) { (*j)["tensors"]["size"] = 8; }, "records 8"},
      {[](json* j) { (*j)["tensors"]["sha256"] = std::string(64, '0'); }, "has sha256"},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    json j = good;
    cases[i].mutate(&j);
    ASSERT_TRUE(WriteFileAtomic(path, j.dump()).ok());
    auto r = ReadCalibration(dir);
    ASSERT_FALSE(r.ok()) << "case " << i << " (" << cases[i].needle << ") accepted";
    EXPECT_TRUE(Contains(r.status(), cases[i].needle)) << "case " << i << ": " << r.status();
    EXPECT_TRUE(Contains(r.status(), dir)) << r.status();
  }
  ASSERT_TRUE(WriteFileAtomic(path, good.dump()).ok());
  ASSERT_TRUE(ReadCalibration(dir).ok());
  // The weights file is checked too: another shape, a missing file.
  const std::string file = JoinPath(dir, good["tensors"]["file"].get<std::string>());
  const std::string bytes = *ReadFile(file);
  json wrong = good;
  wrong["gripper_head"]["crop_width"] = 2;
  ASSERT_TRUE(WriteFileAtomic(path, wrong.dump()).ok());
  EXPECT_TRUE(Contains(ReadCalibration(dir).status(), "of shape [2, 2]"));
  ASSERT_TRUE(WriteFileAtomic(path, good.dump()).ok());
  ASSERT_EQ(::unlink(file.c_str()), 0);
  EXPECT_FALSE(ReadCalibration(dir).ok());
  ASSERT_TRUE(WriteFileAtomic(file, bytes).ok());
  EXPECT_TRUE(ReadCalibration(dir).ok());
  ASSERT_TRUE(WriteFileAtomic(path, "{not json").ok());
  EXPECT_TRUE(Contains(ReadCalibration(dir).status(), "not a valid JSON object"));
}

TEST(Calibration, ModelIdIsTheWeightsOrTheWeightsAndTheCalibration) {
  v2t::ModelMeta m;
  m.weights_sha256 = Sha256Hex("w");
  Calibration c;
  EXPECT_EQ(ModelId(m, c), m.weights_sha256.substr(0, 16));
  c.gate = {true, 0.5, 0.75, "a"};
  const std::string gated = ModelId(m, c);
  // A gated model keeps the id it had before re-ranking, spills, masks and heads existed.
  EXPECT_EQ(gated, Sha256Hex(m.weights_sha256 + " gate 0.5 0.75").substr(0, 16));
  c.gate.calibration = "b";  // a note, not a change of outputs
  c.store_id = "0123456789abcdef";
  EXPECT_EQ(ModelId(m, c), gated);
  c.gate.full_similarity = 0.8;
  EXPECT_NE(ModelId(m, c), gated);
  const std::string no_rerank = ModelId(m, c);
  c.gate.rerank_candidates = 200;  // other references, other outputs
  EXPECT_NE(ModelId(m, c), no_rerank);
  const std::string no_spill = ModelId(m, c);
  c.gate.rerank_spill_weight = 0.35;  // again
  EXPECT_NE(ModelId(m, c), no_spill);
  const std::string patch_grids = ModelId(m, c);
  c.gate.rerank_mask_grow = 6;  // again
  EXPECT_NE(ModelId(m, c), patch_grids);
  const std::string no_head = ModelId(m, c);
  c.gripper = TinyHead();
  const std::string headed = ModelId(m, c);
  EXPECT_NE(headed, no_head);
  c.gripper.calibration = "other";  // a note
  EXPECT_EQ(ModelId(m, c), headed);
  c.gripper.weights[5] += 0.25f;
  EXPECT_NE(ModelId(m, c), headed);
  c.gate = {};
  EXPECT_NE(ModelId(m, c), m.weights_sha256.substr(0, 16));
  // The window check changes outputs; its note does not.
  Calibration w;
  w.window = {true, 0.1, "a"};
  const std::string checked = ModelId(m, w);
  EXPECT_NE(checked, m.weights_sha256.substr(0, 16));
  w.window.calibration = "b";
  EXPECT_EQ(ModelId(m, w), checked);
  w.window.max_median_m = 0.2;
  EXPECT_NE(ModelId(m, w), checked);
}

TEST(WindowAgreement, AWindowFarFromItsReferencesThroughoutIsHandedToThem) {
  WindowAgreement a{true, 0.1, ""};
  // The median decides: one wild frame does not hand a window over, most frames do.
  EXPECT_TRUE(WindowTrusted(a, {0.01, 0.02, 0.5}));
  EXPECT_FALSE(WindowTrusted(a, {0.01, 0.2, 0.5}));
  EXPECT_TRUE(WindowTrusted(a, {0.1}));
  EXPECT_TRUE(WindowTrusted(a, {}));  // no references: nothing to hand the window to
  EXPECT_EQ(WindowMedianDistance({0.3, 0.1, 0.2, 0.4}), 0.25);
  a.enabled = false;
  EXPECT_TRUE(WindowTrusted(a, {5.0}));
  EXPECT_TRUE(ValidateWindowAgreement(a).ok());
  a.enabled = true;
  a.max_median_m = 0;
  EXPECT_FALSE(ValidateWindowAgreement(a).ok());
  a.max_median_m = 10.5;
  EXPECT_FALSE(ValidateWindowAgreement(a).ok());
}

TEST(Calibration, TheStoreItWasCalibratedOnIsChecked) {
  // A store of 2 entries with 8 x 8 masks.
  const std::string dir = JoinPath(testing::ScratchDir(), "store");
  ShardData d;
  d.dim = 2;
  d.patch_dim = 4;
  d.features = {1, 0, 0, 1};
  d.patches.assign(8, 0.5f);
  d.states.assign(8, 0.25f);
  d.episode = {0, 0};
  d.frame = {0, 1};
  d.mask_width = d.mask_height = 8;
  d.masks.assign(2 * ArmMaskWords(8, 8), 0);
  ASSERT_TRUE(
      WriteStore(dir, "silhouette/v1[grid=1]{}", {{"e0", "reach", "canonical"}}, {d}, {}).ok());
  auto store = ReferenceStore::Open(dir);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_EQ((*store)->id().size(), 16u);

  Calibration c;
  c.gate = {true, 0.5, 0.75, "", 20, 0.5, 2};
  SetCalibratedStore(**store, &c);
  EXPECT_EQ(c.store_id, (*store)->id());
  EXPECT_EQ(c.store_mask_width, 8);
  EXPECT_TRUE(CheckCalibrationStore(c, **store).ok());
  // Another store id is served (with a warning): references may have been added.
  c.store_id = "fedcba9876543210";
  EXPECT_TRUE(CheckCalibrationStore(c, **store).ok());
  // Masks of another grid than the grow was chosen on are refused, naming both.
  c.store_mask_width = c.store_mask_height = 224;
  const absl::Status st = CheckCalibrationStore(c, **store);
  EXPECT_EQ(st.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(Contains(st, "224 x 224")) << st;
  EXPECT_TRUE(Contains(st, "8 x 8")) << st;
  // ... unless the gate re-ranks on the patch grids, which every store has.
  c.gate.rerank_mask_grow = 0;
  EXPECT_TRUE(CheckCalibrationStore(c, **store).ok());
}

TEST(ContextGate, WeightRampsFromZeroToFull) {
  EXPECT_EQ(ContextGateWeight({}, -1.0, 0.0), 1.0);  // no gate: the network's output
  const ContextGate g{true, 0.5, 0.75, ""};
  EXPECT_EQ(ContextGateWeight(g, 0.2, 0.0), 0.0);
  EXPECT_EQ(ContextGateWeight(g, 0.5, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(ContextGateWeight(g, 0.5625, 0.0), 0.25);
  EXPECT_DOUBLE_EQ(ContextGateWeight(g, 0.625, 0.0), 0.5);
  EXPECT_EQ(ContextGateWeight(g, 0.75, 0.0), 1.0);
  EXPECT_EQ(ContextGateWeight(g, 1.0, 0.0), 1.0);
}

TEST(ContextGate, ANetworkFarFromItsReferencesIsHandedToThem) {
  ContextGate g{true, 0.5, 0.75, ""};
  g.full_distance_m = 0.02;
  g.zero_distance_m = 0.06;
  EXPECT_TRUE(ChecksAgreement(g));
  EXPECT_EQ(ContextGateWeight(g, 1.0, 0.0), 1.0);
  EXPECT_EQ(ContextGateWeight(g, 1.0, 0.02), 1.0);
  EXPECT_DOUBLE_EQ(ContextGateWeight(g, 1.0, 0.03), 0.75);
  EXPECT_EQ(ContextGateWeight(g, 1.0, 0.06), 0.0);
  EXPECT_EQ(ContextGateWeight(g, 1.0, 0.5), 0.0);
  // The smaller weight wins: similar references do not save a far network, nor the reverse.
  EXPECT_DOUBLE_EQ(ContextGateWeight(g, 0.5625, 0.03), 0.25);
  EXPECT_DOUBLE_EQ(ContextGateWeight(g, 0.6875, 0.04), 0.5);
  // Off (both 0), the distance is not read.
  g.full_distance_m = g.zero_distance_m = 0;
  EXPECT_FALSE(ChecksAgreement(g));
  EXPECT_EQ(ContextGateWeight(g, 1.0, 5.0), 1.0);
}

TEST(ContextGate, AgreementDistancesAreValidated) {
  ContextGate g{true, 0.5, 0.75, ""};
  EXPECT_TRUE(ValidateContextGate(g).ok());
  for (const auto& [full, zero] : {std::pair{0.05, 0.05},
                                   {0.06, 0.05},
                                   {-0.01, 0.05},
                                   {0.0, 11.0},
                                   {0.0, std::nan("")},
                                   {0.01, 0.0}}) {
    g.full_distance_m = full;
    g.zero_distance_m = zero;
    const absl::Status st = ValidateContextGate(g);
    EXPECT_TRUE(Contains(st, "full_distance_m < zero_distance_m")) << full << " " << zero << st;
  }
  g.full_distance_m = 0;
  g.zero_distance_m = 0.05;
  EXPECT_TRUE(ValidateContextGate(g).ok());
}

TEST(ContextGate, TheSpillNeedsTheSilhouettesFourDimensionalPatches) {
  ContextGate g{true, 0.5, 0.75, "", 20, 0.35};
  EXPECT_TRUE(Contains(ValidateSpillLayout(g, {2, 2, 2, 4}), "needs patch_dim 4"));
  EXPECT_TRUE(ValidateSpillLayout(g, {2, 2, 4, 4}).ok());
  g.rerank_spill_weight = 0;
  EXPECT_TRUE(ValidateSpillLayout(g, {2, 2, 2, 4}).ok());
}

TEST(ContextGate, MeanSimilarityIsTheMeanScoreOfTheReferences) {
  EXPECT_EQ(MeanSimilarity({}), 0.0);
  const std::vector<Hit> hits = {{0, 1, 0.5f}, {1, 2, 1.0f}, {0, 3, 0.75f}};
  EXPECT_DOUBLE_EQ(MeanSimilarity(hits), 0.75);
}

}  // namespace
}  // namespace vicx::calib
