#include "client/model/train/trainer.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <set>
#include <sstream>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "client/model/train/checkpoint_fields.h"
#include "client/model/train/data.h"
#include "client/model/train/loss.h"
#include "client/model/train/model.h"
#include "client/model/train/optim.h"
#include "client/model/train/schedule.h"
#include "core/base/file_util.h"
#include "core/base/math_threads.h"
#include "core/base/safetensors.h"
#include "core/base/sha256.h"
#include "core/base/status_macros.h"
#include "core/data/store.h"
#include "core/encoders/encoder.h"

// OpenBLAS's own thread pool (LibTorch's matrix products go to it) spins against LibTorch's
// OpenMP threads when both are > 1: measured 5-10x slower steps on 2 cores. Training therefore
// runs OpenBLAS single-threaded (SetMathThreads(1) below) and leaves the parallelism to LibTorch.

namespace vicx::train {
namespace {

using nlohmann::json;

constexpr int kFinalLossSteps = 50;
constexpr int64_t kCheckpointVersion = 1;
constexpr char kCsvHeader[] = "step,loss,state,smooth,vel,lr,grad_norm,seconds\n";

struct LossRow {
  int64_t step = 0;
  double loss = 0, state = 0, smooth = 0, vel = 0, lr = 0, grad_norm = 0, seconds = 0;
};

std::string CsvLine(const LossRow& r) {
  return absl::StrFormat("%d,%.8g,%.8g,%.8g,%.8g,%.8g,%.8g,%.3f\n", r.step, r.loss, r.state,
                         r.smooth, r.vel, r.lr, r.grad_norm, r.seconds);
}

// Rows of an existing loss.csv with step <= `up_to` (what the checkpoint covers). A torn last
// line from a crash is dropped rather than treated as an error.
absl::StatusOr<std::vector<LossRow>> ReadLossCsv(const std::string& path, int64_t up_to) {
  VICX_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  std::vector<LossRow> rows;
  bool header = true;
  for (absl::string_view line : absl::StrSplit(text, '\n', absl::SkipEmpty())) {
    if (header) {
      header = false;
      continue;
    }
    const std::vector<absl::string_view> f = absl::StrSplit(line, ',');
    LossRow r;
    if (f.size() != 8 || !absl::SimpleAtoi(f[0], &r.step) || !absl::SimpleAtod(f[1], &r.loss) ||
        !absl::SimpleAtod(f[2], &r.state) || !absl::SimpleAtod(f[3], &r.smooth) ||
        !absl::SimpleAtod(f[4], &r.vel) || !absl::SimpleAtod(f[5], &r.lr) ||
        !absl::SimpleAtod(f[6], &r.grad_norm) || !absl::SimpleAtod(f[7], &r.seconds)) {
      spdlog::warn("train: ignoring malformed line in {}: '{}'", path, std::string(line));
      continue;
    }
    if (r.step > up_to) continue;
    if (!rows.empty() && r.step <= rows.back().step) continue;  // never duplicate a step
    rows.push_back(r);
  }
  return rows;
}

// A "nice" tick spacing (1, 2 or 5 x 10^k) giving about `target` ticks over `range`.
double NiceStep(double range, int target) {
  const double raw = range / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (raw <= m * mag) return m * mag;
  }
  return 10 * mag;
}

absl::Status WriteLossPlot(const std::string& path, const std::vector<LossRow>& rows) {
  double lo = std::numeric_limits<double>::infinity(), hi = 0;
  for (const LossRow& r : rows) {
    if (std::isfinite(r.loss) && r.loss > 0) {
      lo = std::min(lo, r.loss);
      hi = std::max(hi, r.loss);
    }
  }
  if (!(hi > 0)) return absl::OkStatus();  // nothing plottable yet
  constexpr int kW = 960, kH = 540, kLeft = 90, kRight = 30, kTop = 50, kBottom = 70;
  cv::Mat img(kH, kW, CV_8UC3, cv::Scalar(255, 255, 255));
  const double ylo = std::floor(std::log10(lo));
  double yhi = std::ceil(std::log10(hi));
  if (yhi <= ylo) yhi = ylo + 1;
  const double x0 = double(rows.front().step);
  double x1 = double(rows.back().step);
  if (x1 <= x0) x1 = x0 + 1;
  auto px = [&](double s) {
    return int(std::lround(kLeft + (s - x0) / (x1 - x0) * (kW - kLeft - kRight)));
  };
  auto py = [&](double v) {
    return int(std::lround(kTop + (yhi - std::log10(v)) / (yhi - ylo) * (kH - kTop - kBottom)));
  };
  const cv::Scalar grid(225, 225, 225), minor(242, 242, 242), ink(0, 0, 0);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  for (double e = ylo; e <= yhi; e += 1) {
    for (int m = 2; m < 10 && e < yhi; ++m) {
      const int y = py(m * std::pow(10.0, e));
      cv::line(img, {kLeft, y}, {kW - kRight, y}, minor, 1);
    }
    const int y = py(std::pow(10.0, e));
    cv::line(img, {kLeft, y}, {kW - kRight, y}, grid, 1);
    cv::putText(img, absl::StrFormat("1e%d", int(e)), {kLeft - 60, y + 5}, font, 0.5, ink, 1,
                cv::LINE_AA);
  }
  const double xs = NiceStep(x1 - x0, 6);
  for (double s = std::ceil(x0 / xs) * xs; s <= x1 + 1e-9; s += xs) {
    const int x = px(s);
    cv::line(img, {x, kTop}, {x, kH - kBottom}, grid, 1);
    const std::string label = absl::StrCat(int64_t(std::llround(s)));
    cv::putText(img, label, {x - 4 * int(label.size()), kH - kBottom + 20}, font, 0.5, ink, 1,
                cv::LINE_AA);
  }
  std::vector<cv::Point> raw, smooth;
  double window_sum = 0;
  std::vector<double> window;
  for (const LossRow& r : rows) {
    if (!std::isfinite(r.loss) || r.loss <= 0) continue;
    raw.emplace_back(px(double(r.step)), py(r.loss));
    window.push_back(r.loss);
    window_sum += r.loss;
    if (window.size() > size_t(kFinalLossSteps)) {
      window_sum -= window[window.size() - kFinalLossSteps - 1];
    }
    const size_t n = std::min(window.size(), size_t(kFinalLossSteps));
    smooth.emplace_back(px(double(r.step)), py(window_sum / double(n)));
  }
  cv::polylines(img, raw, false, cv::Scalar(190, 190, 190), 1, cv::LINE_AA);
  cv::polylines(img, smooth, false, cv::Scalar(180, 90, 20), 2, cv::LINE_AA);
  cv::rectangle(img, {kLeft, kTop}, {kW - kRight, kH - kBottom}, ink, 1);
  cv::putText(img, "V2T-ICON training loss (grey: per step; blue: mean of the last 50 steps)",
              {kLeft, kTop - 18}, font, 0.55, ink, 1, cv::LINE_AA);
  cv::putText(img, "step", {(kLeft + kW - kRight) / 2 - 16, kH - 20}, font, 0.6, ink, 1,
              cv::LINE_AA);
  // OpenCV draws only horizontal text: draw the y label flat and rotate it into place.
  cv::Mat label(24, 200, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(label, "loss (log scale)", {10, 17}, font, 0.6, ink, 1, cv::LINE_AA);
  cv::rotate(label, label, cv::ROTATE_90_COUNTERCLOCKWISE);
  const int ly = (kTop + kH - kBottom) / 2 - label.rows / 2;
  label.copyTo(img(cv::Rect(4, std::max(0, ly), label.cols, label.rows)));
  std::vector<uchar> png;
  if (!cv::imencode(".png", img, png)) return absl::InternalError("cannot encode loss.png");
  return WriteFileAtomic(path,
                         absl::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

struct Optimizers {
  Muon muon;
  AdamW adamw;
};

struct CheckpointState {
  int64_t step = 0;
  int64_t steps = 0;  // --steps of the invocation that wrote it
  std::array<uint64_t, 4> rng{};
  double seconds = 0;
};

absl::Status SaveCheckpoint(const std::string& path, V2tIcon& model, const Optimizers& opt,
                            const CheckpointState& st,
                            const std::map<std::string, std::string>& def) {
  torch::serialize::OutputArchive ar;
  ar.write("version", torch::tensor(kCheckpointVersion, torch::kLong));
  ar.write("definition", StringTensor(json(def).dump()));
  ar.write("step", torch::tensor(st.step, torch::kLong));
  ar.write("steps", torch::tensor(st.steps, torch::kLong));
  torch::Tensor rng = torch::empty({4}, torch::kLong);
  std::memcpy(rng.data_ptr<int64_t>(), st.rng.data(), sizeof(st.rng));
  ar.write("rng", rng);
  ar.write("seconds", torch::tensor(st.seconds, torch::kDouble));
  for (const auto& p : model->named_parameters()) ar.write("model." + p.key(), p.value().detach());
  opt.muon.Save(&ar, "muon.");
  opt.adamw.Save(&ar, "adamw.");
  std::ostringstream os;
  ar.save_to(os);
  return WriteFileAtomic(path, os.str());
}

absl::StatusOr<CheckpointState> LoadCheckpoint(const std::string& path, const std::string& out,
                                               const std::map<std::string, std::string>& def,
                                               V2tIcon& model, Optimizers* opt) {
  VICX_ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
  torch::serialize::InputArchive ar;
  ar.load_from(bytes.data(), bytes.size());
  auto read = [&](const std::string& key, torch::Tensor* t) {
    return ReadCheckpointTensor(ar, key, path, t);
  };
  torch::Tensor t;
  VICX_RETURN_IF_ERROR(read("version", &t));
  if (t.item<int64_t>() != kCheckpointVersion) {
    return absl::FailedPreconditionError(absl::StrCat("checkpoint '", path, "' has version ",
                                                      t.item<int64_t>(), ", expected ",
                                                      kCheckpointVersion));
  }
  VICX_RETURN_IF_ERROR(read("definition", &t));
  VICX_RETURN_IF_ERROR(CheckRunDefinition(t, def, out, path));
  CheckpointState st;
  VICX_RETURN_IF_ERROR(read("step", &t));
  st.step = t.item<int64_t>();
  VICX_RETURN_IF_ERROR(read("steps", &t));
  st.steps = t.item<int64_t>();
  VICX_RETURN_IF_ERROR(read("rng", &t));
  if (t.numel() != 4) return absl::DataLossError(absl::StrCat("checkpoint '", path, "': bad rng"));
  t = t.to(torch::kLong).contiguous();
  std::memcpy(st.rng.data(), t.data_ptr<int64_t>(), sizeof(st.rng));
  VICX_RETURN_IF_ERROR(read("seconds", &t));
  st.seconds = t.item<double>();
  VICX_RETURN_IF_ERROR(ReadModuleParameters(ar, *model, "model.", path));
  VICX_RETURN_IF_ERROR(opt->muon.Load(&ar, "muon."));
  VICX_RETURN_IF_ERROR(opt->adamw.Load(&ar, "adamw."));
  return st;
}

std::string Hms(double seconds) {
  const auto s = int64_t(std::max(0.0, seconds));
  return absl::StrFormat("%d:%02d:%02d", s / 3600, (s / 60) % 60, s % 60);
}

double FinalLoss(const std::vector<LossRow>& rows) {
  if (rows.empty()) return 0;
  const size_t n = std::min(rows.size(), size_t(kFinalLossSteps));
  double sum = 0;
  for (size_t i = rows.size() - n; i < rows.size(); ++i) sum += rows[i].loss;
  return sum / double(n);
}

std::string RefsSampling(const TrainConfig& c) {
  return absl::StrFormat(
      "references of a frame: its top-%d neighbours by global-feature cosine among frames of "
      "other episodes; per window, with probability %g all %d, else a count uniform in 0..%d "
      "for the whole window (capped per frame by the neighbours it has)",
      c.arch.max_refs, c.full_refs_prob, c.arch.max_refs, std::max(0, c.arch.max_refs - 1));
}

json AugmentationJson(const TrainConfig& c, const TrainingData& data) {
  json views = json::array();
  for (const TrainingData::View& v : data.views)
    views.push_back({{"store", v.store_dir},
                     {"arm_morph_px", v.arm_morph},
                     {"embodiments", v.embodiments},
                     {"frames", v.rows()}});
  return {{"window_prob", data.views.empty() ? 0.0 : c.augment_prob},
          {"own_refs_prob", data.views.empty() ? 0.0 : c.own_refs_prob},
          {"views", views},
          {"what",
           "a window drawn from a view takes its query images from a store of the same "
           "rollouts in another look (its arms, grown/shrunk by arm_morph_px), and its "
           "references from the main store retrieved with the view's global features, or "
           "with probability own_refs_prob from the view's own other episodes"}};
}

absl::Status Export(const TrainConfig& c, const ReferenceStore& store,
                    const v2t::ImageLayout& layout, const TrainingData& data, V2tIcon& model,
                    const std::vector<LossRow>& history, double seconds) {
  std::vector<NamedTensor> named = model->ToNamedTensors();
  std::map<std::string, NamedTensor*> by_name;
  for (NamedTensor& t : named) by_name[t.name] = &t;
  std::vector<NamedTensor> ordered;
  for (const auto& [name, shape] : v2t::ExpectedTensors(c.arch)) {
    auto it = by_name.find(name);
    if (it == by_name.end() || it->second->shape != shape) {
      return absl::InternalError(
          absl::StrCat("model export: tensor '", name, "' is missing or mis-shaped"));
    }
    ordered.push_back(std::move(*it->second));
    by_name.erase(it);
  }
  if (!by_name.empty()) {
    return absl::InternalError(
        absl::StrCat("model export: unexpected tensor '", by_name.begin()->first, "'"));
  }
  VICX_ASSIGN_OR_RETURN(std::string bytes, EncodeSafetensors(ordered, {{"format", "pt"}}));
  VICX_RETURN_IF_ERROR(WriteFileAtomic(JoinPath(c.out, kWeightsFile), bytes));

  std::set<std::string> tasks;
  for (const StoreEpisode& e : store.episodes()) tasks.insert(e.task);
  json training = {
      {"preset", c.preset},
      {"steps", c.steps},
      {"batch", c.batch},
      {"lr", c.lr},
      {"weight_decay", c.weight_decay},
      {"warmup_frac", c.warmup_frac},
      {"grad_clip", c.grad_clip},
      {"seed", c.seed},
      {"optimizer", "muon (hidden matrices) + adamw (embeddings, decoder, norms, biases)"},
      {"store", c.store},
      {"episodes", data.num_episodes},
      {"frames", data.rows},
      {"tasks", std::vector<std::string>(tasks.begin(), tasks.end())},
      {"refs_sampling", RefsSampling(c)},
      {"augmentation", AugmentationJson(c, data)},
      {"shift", {{"window_prob", c.shift_prob}, {"max_cells", c.shift_cells}}},
      {"final_loss", FinalLoss(history)},
      {"seconds", seconds}};
  v2t::ModelMeta meta;
  meta.arch = c.arch;
  meta.encoder_id = store.encoder_id();
  meta.layout = layout;
  meta.bounds = store.bounds();
  meta.training_json = training.dump();
  meta.git_revision = GitRevision();
  meta.weights_file = kWeightsFile;
  meta.weights_size = bytes.size();
  meta.weights_sha256 = Sha256Hex(bytes);
  return v2t::WriteModelJson(JoinPath(c.out, v2t::kModelJson), meta);
}

absl::StatusOr<TrainSummary> Train(const TrainConfig& config) {
  TrainConfig c = config;
  VICX_RETURN_IF_ERROR(ValidateTrainConfig(c));
  VICX_ASSIGN_OR_RETURN(auto store, ReferenceStore::Open(c.store));
  VICX_RETURN_IF_ERROR(MakeDirs(c.out));
  VICX_ASSIGN_OR_RETURN(FileLock lock, FileLock::Acquire(JoinPath(c.out, ".lock")));
  SetMathThreads(c.threads);  // for the neighbour search, before LibTorch runs
  VICX_ASSIGN_OR_RETURN(auto encoder, MakeEncoderFor(store->encoder_id()));
  const v2t::ImageLayout layout{encoder->grid_h(), encoder->grid_w(), encoder->patch_dim(),
                                encoder->global_dim()};
  if (layout.grid_h * layout.grid_w * layout.patch_dim != store->patch_dim() ||
      layout.global_dim != store->dim()) {
    return absl::FailedPreconditionError(absl::StrCat(
        "store '", c.store, "' holds ", store->patch_dim(), " patch values and ", store->dim(),
        " global values per entry, but its encoder ", store->encoder_id(), " gives ", layout.grid_h,
        " x ", layout.grid_w, " x ", layout.patch_dim, " and ", layout.global_dim));
  }
  c.arch.image_dim = store->image_dim();
  VICX_RETURN_IF_ERROR(v2t::ValidateArchitecture(c.arch));

  DataOptions dopt;
  dopt.max_refs = c.arch.max_refs;
  dopt.cache_dir = c.out;
  dopt.threads = c.threads;
  dopt.progress = c.progress;
  dopt.own_refs = c.own_refs_prob > 0;
  VICX_ASSIGN_OR_RETURN(TrainingData data, LoadTrainingData(*store, c.store, dopt));
  for (const std::string& view : c.augment_stores) {
    VICX_RETURN_IF_ERROR(AddAugmentedView(*store, c.store, view, dopt, &data));
  }
  ShiftOptions shift{c.shift_prob,  c.shift_cells,    layout.grid_h,
                     layout.grid_w, layout.patch_dim, layout.global_dim};
  if (c.shift_prob > 0 && layout.global_dim != layout.grid_h * layout.grid_w) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--shift-prob: the encoder's global feature (", layout.global_dim,
        " values) is not a grid of its ", layout.grid_h, " x ", layout.grid_w, " patch grid"));
  }
  WindowSampler sampler(data, c.arch.window, c.full_refs_prob, c.seed, c.augment_prob, shift,
                        c.own_refs_prob);
  if (sampler.num_windows() == 0) {
    return absl::FailedPreconditionError(absl::StrCat("store '", c.store, "' has no episode of ",
                                                      c.arch.window, " or more frames (--window)"));
  }
  for (size_t k = 0; k < data.views.size(); ++k) {
    if (sampler.view_windows(k) == 0) {
      return absl::FailedPreconditionError(
          absl::StrCat("--augment-stores: '", data.views[k].store_dir, "' covers no run of ",
                       c.arch.window, " or more frames of the store (--window)"));
    }
  }
  int64_t full = 0;
  for (int64_t r = 0; r < data.rows && c.arch.max_refs > 0; ++r)
    full += data.neighbours[size_t(r) * size_t(c.arch.max_refs) + size_t(c.arch.max_refs - 1)] >= 0;
  spdlog::info(
      "train: {} frames in {} episodes; {} runs of >= {} frames give {} windows, {} shorter runs "
      "skipped; {:.1f}% of frames have all {} references",
      data.rows, data.num_episodes, sampler.usable_sequences(), c.arch.window,
      sampler.num_windows(), sampler.skipped_sequences(),
      data.rows > 0 ? 100.0 * double(c.arch.max_refs > 0 ? full : data.rows) / double(data.rows)
                    : 0.0,
      c.arch.max_refs);

  SetMathThreads(1);
  torch::set_num_threads(c.threads);
  torch::manual_seed(c.seed);
  V2tIcon model(c.arch);
  std::vector<NamedParam> muon_params, adam_params;
  std::vector<torch::Tensor> all_params;
  int64_t n_params = 0, n_muon = 0;
  for (const auto& p : model->named_parameters()) {
    n_params += p.value().numel();
    if (IsMuonParameter(p.key())) {
      n_muon += p.value().numel();
      muon_params.push_back({p.key(), p.value()});
    } else {
      adam_params.push_back({p.key(), p.value()});
    }
    all_params.push_back(p.value());
  }
  MuonOptions mo;
  mo.weight_decay = c.weight_decay;
  AdamWOptions ao;
  ao.weight_decay = c.weight_decay;
  Optimizers opt{Muon(muon_params, mo), AdamW(adam_params, ao)};
  spdlog::info("train: {} parameters ({} in {} Muon matrices), {} threads", n_params, n_muon,
               muon_params.size(), c.threads);

  VICX_ASSIGN_OR_RETURN(std::string manifest_sha, Sha256File(JoinPath(c.store, "manifest.json")));
  const std::map<std::string, std::string> def = RunDefinition(c, manifest_sha);
  const std::string ckpt_path = JoinPath(c.out, kCheckpointFile);
  const std::string csv_path = JoinPath(c.out, kLossCsv);
  CheckpointState st;
  st.steps = c.steps;
  if (PathExists(ckpt_path)) {
    VICX_ASSIGN_OR_RETURN(st, LoadCheckpoint(ckpt_path, c.out, def, model, &opt));
    if (st.step > c.steps) {
      return absl::InvalidArgumentError(absl::StrCat("--steps: the checkpoint in '", c.out,
                                                     "' is already at step ", st.step,
                                                     ", beyond --steps ", c.steps));
    }
    sampler.set_rng_state(st.rng);
    if (st.steps != c.steps) {
      spdlog::info("train: run planned for {} steps now goes to {}; the lr schedule follows",
                   st.steps, c.steps);
    }
    spdlog::info("train: resuming from {} at step {}", ckpt_path, st.step);
    st.steps = c.steps;
  }
  std::vector<LossRow> history;
  if (st.step > 0 && PathExists(csv_path)) {
    VICX_ASSIGN_OR_RETURN(history, ReadLossCsv(csv_path, st.step));
  }
  {
    // Rows logged after the last checkpoint are redone: drop them so no step appears twice.
    std::string text = kCsvHeader;
    for (const LossRow& r : history) text += CsvLine(r);
    VICX_RETURN_IF_ERROR(WriteFileAtomic(csv_path, text));
  }
  std::unique_ptr<FILE, int (*)(FILE*)> csv(std::fopen(csv_path.c_str(), "a"), &std::fclose);
  if (!csv) return absl::InternalError(absl::StrCat("cannot append to '", csv_path, "'"));

  const LrSchedule schedule{c.lr, c.steps, c.warmup_frac, 0.1};
  const int64_t start_step = st.step;
  const int64_t end_step = c.stop_after >= 0 ? std::min(c.steps, st.step + c.stop_after) : c.steps;
  const double seconds_before = st.seconds;
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  auto checkpoint = [&]() -> absl::Status {
    if (std::fflush(csv.get()) != 0)
      return absl::InternalError(absl::StrCat("cannot write '", csv_path, "'"));
    st.rng = sampler.rng_state();
    st.seconds = seconds_before + elapsed();
    VICX_RETURN_IF_ERROR(SaveCheckpoint(ckpt_path, model, opt, st, def));
    return WriteLossPlot(JoinPath(c.out, kLossPng), history);
  };

  Batch batch;
  const auto f32 = torch::TensorOptions().dtype(torch::kFloat);
  model->train();
  while (st.step < end_step) {
    sampler.Sample(c.batch, &batch);
    const int64_t b = batch.batch, t = batch.window, n = batch.refs, d = batch.image_dim;
    const torch::Tensor query = torch::from_blob(batch.query.data(), {b, t, d}, f32);
    const torch::Tensor ref_image = torch::from_blob(batch.ref_image.data(), {b, t, n, d}, f32);
    const torch::Tensor ref_state = torch::from_blob(batch.ref_state.data(), {b, t, n, 4}, f32);
    const torch::Tensor num_valid = torch::from_blob(batch.num_valid.data(), {b, t},
                                                     torch::TensorOptions().dtype(torch::kLong));
    const torch::Tensor target = torch::from_blob(batch.target.data(), {b, t, 4}, f32);
    const LossTerms loss = V2tLoss(model->forward(query, ref_image, ref_state, num_valid), target);
    model->zero_grad(/*set_to_none=*/true);
    loss.total.backward();
    LossRow row;
    row.grad_norm = ClipGradNorm(all_params, c.grad_clip);
    row.lr = schedule.At(st.step);
    opt.muon.Step(row.lr);
    opt.adamw.Step(row.lr);
    ++st.step;
    row.step = st.step;
    row.loss = loss.total.item<double>();
    row.state = loss.state.item<double>();
    row.smooth = loss.smooth.item<double>();
    row.vel = loss.vel.item<double>();
    row.seconds = seconds_before + elapsed();
    if (!std::isfinite(row.loss) || !std::isfinite(row.grad_norm)) {
      return absl::InternalError(absl::StrCat("step ", st.step, ": the loss diverged (", row.loss,
                                              "); try a lower --lr. The last "
                                              "checkpoint is kept"));
    }
    std::fputs(CsvLine(row).c_str(), csv.get());
    history.push_back(row);
    if (st.step % c.log_every == 0 || st.step == end_step) {
      const double rate = double(st.step - start_step) / std::max(1e-9, elapsed());
      spdlog::info(
          "step {}/{} loss {:.5f} (state {:.5f} smooth {:.5f} vel {:.5f}) lr {:.2e} |g| {:.3f}  "
          "{:.2f} steps/s  ETA {}",
          st.step, c.steps, row.loss, row.state, row.smooth, row.vel, row.lr, row.grad_norm, rate,
          Hms(double(c.steps - st.step) / std::max(rate, 1e-9)));
    }
    if (st.step % c.checkpoint_every == 0 || st.step == end_step)
      VICX_RETURN_IF_ERROR(checkpoint());
  }
  if (st.step == start_step) VICX_RETURN_IF_ERROR(checkpoint());  // nothing to do; keep outputs

  TrainSummary sum;
  sum.start_step = start_step;
  sum.step = st.step;
  sum.seconds = seconds_before + elapsed();
  sum.steps_per_second = double(st.step - start_step) / std::max(1e-9, elapsed());
  sum.final_loss = FinalLoss(history);
  if (st.step == c.steps) {
    VICX_RETURN_IF_ERROR(Export(c, *store, layout, data, model, history, sum.seconds));
    sum.complete = true;
    spdlog::info("train: done: {} steps, final loss {:.5f}, {}; model in {}", st.step,
                 sum.final_loss, Hms(sum.seconds), c.out);
  } else {
    spdlog::info("train: stopped at step {}/{}; rerun the same command to continue", st.step,
                 c.steps);
  }
  return sum;
}

absl::Status CheckRange(const char* flag, double v, double lo, double hi) {
  if (!(v >= lo && v <= hi)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--", flag, ": ", v, " is outside ", lo, "..", hi));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status ApplyPreset(const std::string& name, TrainConfig* c) {
  v2t::Architecture& a = c->arch;
  a.mlp_ratio = 4;
  a.window = 25;
  a.max_refs = 5;
  c->weight_decay = 0.01;
  c->warmup_frac = 0.1;
  if (name == "paper") {
    a.hidden = 256;
    a.heads = 8;
    a.ref_layers = 4;
    a.temp_layers = 4;
    a.rounds = 3;
    c->batch = 8;
    c->steps = 8000;
    c->lr = 1e-4;
  } else if (name == "cpu") {
    // Half the paper's width, 3 + 3 blocks and its 3 rounds: about 3 steps/s at batch 16 on
    // two cores, so 5,000 steps take about half an hour. Fewer steps than the paper's 8,000 at
    // batch 8 ask for a 10x higher learning rate.
    a.hidden = 128;
    a.heads = 4;
    a.ref_layers = 3;
    a.temp_layers = 3;
    a.rounds = 3;
    c->batch = 16;
    c->steps = 5000;
    c->lr = 1e-3;
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("--preset: unknown preset '", name, "' (paper or cpu)"));
  }
  c->preset = name;
  return absl::OkStatus();
}

absl::Status ValidateTrainConfig(const TrainConfig& c) {
  if (c.store.empty()) return absl::InvalidArgumentError("--store: a store directory is required");
  if (c.out.empty()) return absl::InvalidArgumentError("--out: an output directory is required");
  if (c.preset != "paper" && c.preset != "cpu")
    return absl::InvalidArgumentError(
        absl::StrCat("--preset: unknown preset '", c.preset, "' (paper or cpu)"));
  const v2t::Architecture& a = c.arch;
  VICX_RETURN_IF_ERROR(CheckRange("hidden", a.hidden, 2, 16384));
  VICX_RETURN_IF_ERROR(CheckRange("heads", a.heads, 1, a.hidden));
  if (a.hidden % a.heads != 0 || (a.hidden / a.heads) % 2 != 0) {
    return absl::InvalidArgumentError(absl::StrCat("--heads: hidden ", a.hidden, " / heads ",
                                                   a.heads, " must be an even whole number"));
  }
  VICX_RETURN_IF_ERROR(CheckRange("ref-layers", a.ref_layers, 1, 256));
  VICX_RETURN_IF_ERROR(CheckRange("temp-layers", a.temp_layers, 1, 256));
  VICX_RETURN_IF_ERROR(CheckRange("rounds", a.rounds, 1, 64));
  VICX_RETURN_IF_ERROR(CheckRange("mlp-ratio", a.mlp_ratio, 1, 64));
  VICX_RETURN_IF_ERROR(CheckRange("window", a.window, 1, 100000));
  VICX_RETURN_IF_ERROR(CheckRange("max-refs", a.max_refs, 0, 1024));
  VICX_RETURN_IF_ERROR(CheckRange("batch", c.batch, 1, 65536));
  VICX_RETURN_IF_ERROR(CheckRange("steps", double(c.steps), 1, 1e9));
  VICX_RETURN_IF_ERROR(CheckRange("lr", c.lr, 1e-12, 10));
  VICX_RETURN_IF_ERROR(CheckRange("weight-decay", c.weight_decay, 0, 1));
  VICX_RETURN_IF_ERROR(CheckRange("warmup-frac", c.warmup_frac, 0, 1));
  VICX_RETURN_IF_ERROR(CheckRange("full-refs-prob", c.full_refs_prob, 0, 1));
  VICX_RETURN_IF_ERROR(CheckRange("augment-prob", c.augment_prob, 0, 1));
  VICX_RETURN_IF_ERROR(CheckRange("own-refs-prob", c.own_refs_prob, 0, 1));
  VICX_RETURN_IF_ERROR(CheckRange("shift-prob", c.shift_prob, 0, 1));
  VICX_RETURN_IF_ERROR(CheckRange("shift-cells", c.shift_cells, 1, 64));
  VICX_RETURN_IF_ERROR(CheckRange("grad-clip", c.grad_clip, 1e-12, 1e12));
  VICX_RETURN_IF_ERROR(CheckRange("threads", c.threads, 1, 256));
  VICX_RETURN_IF_ERROR(CheckRange("log-every", c.log_every, 1, 1e9));
  VICX_RETURN_IF_ERROR(CheckRange("checkpoint-every", c.checkpoint_every, 1, 1e9));
  return absl::OkStatus();
}

std::map<std::string, std::string> RunDefinition(const TrainConfig& c,
                                                 const std::string& store_key) {
  auto num = [](double v) { return absl::StrFormat("%.17g", v); };
  const v2t::Architecture& a = c.arch;
  std::map<std::string, std::string> def = {
      {"store", absl::StrCat("manifest sha256 ", store_key)},
      {"preset", c.preset},
      {"hidden", absl::StrCat(a.hidden)},
      {"heads", absl::StrCat(a.heads)},
      {"ref-layers", absl::StrCat(a.ref_layers)},
      {"temp-layers", absl::StrCat(a.temp_layers)},
      {"rounds", absl::StrCat(a.rounds)},
      {"mlp-ratio", absl::StrCat(a.mlp_ratio)},
      {"window", absl::StrCat(a.window)},
      {"max-refs", absl::StrCat(a.max_refs)},
      {"batch", absl::StrCat(c.batch)},
      {"lr", num(c.lr)},
      {"weight-decay", num(c.weight_decay)},
      {"warmup-frac", num(c.warmup_frac)},
      {"full-refs-prob", num(c.full_refs_prob)},
      {"grad-clip", num(c.grad_clip)},
      {"augment-stores", absl::StrJoin(c.augment_stores, ",")},
      {"augment-prob", num(c.augment_prob)},
      {"shift-prob", num(c.shift_prob)},
      {"shift-cells", absl::StrCat(c.shift_cells)},
      {"seed", absl::StrCat(c.seed)}};
  // Recorded only when set, so that runs from before the option still resume.
  if (a.decoder_anchor != v2t::DecoderAnchor::kNone) {
    def["decoder-anchor"] = v2t::DecoderAnchorName(a.decoder_anchor);
  }
  if (c.own_refs_prob > 0) def["own-refs-prob"] = num(c.own_refs_prob);
  return def;
}

absl::StatusOr<TrainSummary> RunTraining(const TrainConfig& config) {
  try {
    return Train(config);
  } catch (const c10::Error& e) {
    return absl::InternalError(absl::StrCat("LibTorch: ", e.what_without_backtrace()));
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("train: ", e.what()));
  }
}

}  // namespace vicx::train
