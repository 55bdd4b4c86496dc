#include "core/translator/translator.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <optional>
#include <set>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/base/parallel_runs.h"
#include "core/base/status_macros.h"
#include "core/calibration/rerank.h"

namespace vicx {
namespace {

// A video longer than this is almost certainly a client bug; it also bounds request memory.
constexpr int kMaxVideoFrames = 4096;

absl::Status CheckFrameCount(size_t n) {
  if (n == 0) return absl::InvalidArgumentError("frames: the video has no frames");
  if (n > size_t(kMaxVideoFrames)) {
    return absl::InvalidArgumentError(
        absl::StrCat("frames: ", n, " frames, at most ", kMaxVideoFrames));
  }
  return absl::OkStatus();
}

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// The outputs a runner gave must be one per window it was handed.
absl::Status CheckOutputs(size_t windows, size_t outputs) {
  if (windows == outputs) return absl::OkStatus();
  return absl::InternalError(
      absl::StrCat("the window runner gave ", outputs, " outputs for ", windows, " windows"));
}

}  // namespace

absl::Status EngineRunner::Run(std::vector<v2t::Window> windows,
                               std::vector<std::vector<float>>* outputs,
                               TranslateTimings* timings) {
  const auto t0 = std::chrono::steady_clock::now();
  VICX_RETURN_IF_ERROR(engine_.Forward(windows, outputs));
  timings->model_ms += MsSince(t0);
  return absl::OkStatus();
}

std::vector<float> ImageVector(const ImageFeatures& f) {
  std::vector<float> v(f.patches);
  v.insert(v.end(), f.global.begin(), f.global.end());
  return v;
}

absl::Span<const Hit> ModelRefs(const std::vector<Hit>& hits, int num_refs) {
  return absl::MakeConstSpan(hits).first(std::min(hits.size(), size_t(std::max(num_refs, 0))));
}

RobotState MeanState(absl::Span<const RobotState> states) {
  RobotState mean{0, 0, 0, 0};
  if (states.empty()) return mean;
  for (const RobotState& s : states) {
    for (int d = 0; d < kStateDim; ++d) mean[d] += s[d];
  }
  for (float& v : mean) v /= float(states.size());
  return mean;
}

std::vector<std::string> TrainingTasksMissingFromStore(const ReferenceStore& store,
                                                       const v2t::ModelMeta& meta) {
  const nlohmann::json training = nlohmann::json::parse(meta.training_json, nullptr, false);
  if (training.is_discarded() || !training.is_object()) return {};
  const auto it = training.find("tasks");
  if (it == training.end() || !it->is_array()) return {};
  std::set<std::string> have;
  for (const StoreEpisode& e : store.episodes()) have.insert(e.task);
  std::vector<std::string> missing;
  for (const nlohmann::json& task : *it) {
    if (task.is_string() && !have.count(task.get<std::string>()))
      missing.push_back(task.get<std::string>());
  }
  return missing;
}

absl::StatusOr<std::unique_ptr<Translator>> Translator::Create(const ReferenceStore* store,
                                                               const v2t::Engine* engine,
                                                               calib::Calibration calibration,
                                                               SearchFn search) {
  const v2t::ModelMeta& m = engine->meta();
  if (m.encoder_id != store->encoder_id()) {
    return absl::FailedPreconditionError(
        absl::StrCat("the model was trained with encoder '", m.encoder_id,
                     "' but the store holds features of '", store->encoder_id(), "'"));
  }
  if (m.arch.image_dim != store->image_dim()) {
    return absl::FailedPreconditionError(
        absl::StrCat("the model reads ", m.arch.image_dim, "-D image vectors, the store holds ",
                     store->image_dim(), "-D (patch_dim ", store->patch_dim(), ")"));
  }
  VICX_RETURN_IF_ERROR(calib::ValidateCalibration(calibration));
  VICX_RETURN_IF_ERROR(calib::ValidateSpillLayout(calibration.gate, m.layout));
  VICX_RETURN_IF_ERROR(calib::CheckCalibrationStore(calibration, *store));
  if (const std::vector<std::string> missing = TrainingTasksMissingFromStore(*store, m);
      !missing.empty()) {
    // Served anyway (a smaller pool is a legitimate experiment), but a pool without the tasks the
    // model learned its references from translates their workspace far worse.
    spdlog::warn(
        "the reference store has no episodes of {} that the model's training pool had; "
        "rebuild it from the default `vicx collect` dataset to get the model's accuracy",
        absl::StrJoin(missing, ", "));
  }
  std::unique_ptr<Translator> t(new Translator());
  t->store_ = store;
  t->engine_ = engine;
  t->model_id_ = calib::ModelId(m, calibration);
  t->calibration_ = std::move(calibration);
  t->search_ = std::move(search);
  VICX_ASSIGN_OR_RETURN(t->encoder_, MakeEncoderFor(store->encoder_id()));
  spdlog::info("translator: model {} ({}), store {}", t->model_id_,
               calib::DescribeCalibration(t->calibration_), store->id());
  return t;
}

bool Translator::uses_masks() const {
  return calib::ReRanksOnMasks(calibration_.gate) && store_->mask_width() > 0;
}

absl::StatusOr<LoadedTranslator> LoadTranslator(const std::string& model_dir,
                                                const std::string& store_dir) {
  LoadedTranslator t;
  VICX_ASSIGN_OR_RETURN(t.store, ReferenceStore::Open(store_dir, /*verify_checksums=*/true));
  VICX_ASSIGN_OR_RETURN(t.engine, v2t::Engine::Load(model_dir, t.store->encoder_id()));
  VICX_ASSIGN_OR_RETURN(calib::Calibration c, calib::ReadCalibration(model_dir));
  VICX_ASSIGN_OR_RETURN(t.translator,
                        Translator::Create(t.store.get(), t.engine.get(), std::move(c)));
  return t;
}

absl::StatusOr<EncodedVideo> Translator::Encode(std::vector<Image> arm_frames, int first,
                                                int threads) const {
  VICX_RETURN_IF_ERROR(CheckFrameCount(arm_frames.size()));
  const auto t0 = std::chrono::steady_clock::now();
  EncodedVideo v;
  v.features.resize(arm_frames.size());
  size_t failed = 0;
  const absl::Status st = ParallelRuns(
      arm_frames.size(), threads,
      [&](size_t i) -> absl::Status {
        VICX_RETURN_IF_ERROR(encoder_->Encode(arm_frames[i], &v.features[i]));
        if (uses_masks()) {
          VICX_ASSIGN_OR_RETURN(
              v.features[i].arm_mask,
              MakeArmMask(arm_frames[i], store_->mask_width(), store_->mask_height()));
        }
        return absl::OkStatus();
      },
      &failed);
  if (!st.ok()) {
    return absl::Status(st.code(),
                        absl::StrCat("frames[", first + int(failed), "]: ", st.message()));
  }
  if (calibration_.gripper.enabled) v.arm_frames = std::move(arm_frames);
  v.encode_ms = MsSince(t0);
  return v;
}

absl::StatusOr<Translation> Translator::Translate(std::vector<Image> arm_frames,
                                                  const TranslateOptions& options,
                                                  WindowRunner* runner) const {
  VICX_ASSIGN_OR_RETURN(const EncodedVideo video,
                        Encode(std::move(arm_frames), 0, options.encode_threads));
  return Translate(video, options, runner);
}

absl::Status Translator::CheckOptions(const TranslateOptions& o) const {
  const v2t::Architecture& arch = engine_->meta().arch;
  if (o.num_refs < 0 || o.num_refs > arch.max_refs) {
    return absl::InvalidArgumentError(absl::StrCat("num_refs: ", o.num_refs, " is outside 0..",
                                                   arch.max_refs, " (the model's context size)"));
  }
  if (o.overlap < 0 || o.overlap >= arch.window) {
    return absl::InvalidArgumentError(absl::StrCat("overlap: must be within 0..", arch.window - 1));
  }
  return absl::OkStatus();
}

absl::StatusOr<Translation> Translator::Translate(const EncodedVideo& video,
                                                  const TranslateOptions& o,
                                                  WindowRunner* runner) const {
  const std::vector<ImageFeatures>& frames = video.features;
  VICX_RETURN_IF_ERROR(CheckFrameCount(frames.size()));
  VICX_RETURN_IF_ERROR(CheckOptions(o));
  EngineRunner local(*engine_);
  if (runner == nullptr) runner = &local;
  VICX_RETURN_IF_ERROR(runner->Alive());
  const v2t::Architecture& arch = engine_->meta().arch;
  const int n = int(frames.size());
  Translation out;
  out.timings.encode_ms = video.encode_ms;
  // N = 0 needs no search, unless the caller wants references back (then max_refs of them).
  const int k = o.num_refs > 0 ? o.num_refs : (o.keep_refs ? arch.max_refs : 0);
  const auto t0 = std::chrono::steady_clock::now();
  VICX_ASSIGN_OR_RETURN(std::vector<std::vector<Hit>> hits, Retrieve(frames, k, o));
  out.timings.retrieve_ms = MsSince(t0);
  VICX_RETURN_IF_ERROR(runner->Alive());

  const std::vector<std::pair<int, int>> spans = v2t::WindowSpans(n, arch.window, o.overlap);
  std::vector<v2t::Window> windows;
  for (const auto& [start, len] : spans) {
    windows.push_back(MakeWindow(frames, hits, start, len, o.num_refs));
  }
  std::vector<std::vector<float>> outputs;
  VICX_RETURN_IF_ERROR(runner->Run(std::move(windows), &outputs, &out.timings));
  VICX_RETURN_IF_ERROR(CheckOutputs(spans.size(), outputs.size()));
  CheckWindowAgreement(spans, hits, o.num_refs, o.context_gate, &outputs, &out.window_median_m);

  const std::vector<float> blended = v2t::BlendWindows(n, spans, outputs);
  out.states.resize(size_t(n));
  const int gated_refs = o.context_gate ? o.num_refs : 0;
  for (int i = 0; i < n; ++i) {
    out.states[size_t(i)] = OutputState(blended, i, ModelRefs(hits[size_t(i)], gated_refs));
    if (size_t(i) < video.arm_frames.size()) {
      ApplyGripperHead(video.arm_frames[size_t(i)], &out.states[size_t(i)]);
    }
  }
  if (o.keep_refs) out.refs = std::move(hits);
  return out;
}

absl::StatusOr<std::vector<std::vector<Hit>>> Translator::Retrieve(
    const std::vector<ImageFeatures>& frames, int k, const TranslateOptions& o) const {
  const int n = int(frames.size()), dim = store_->dim(), image_dim = engine_->meta().arch.image_dim;
  std::vector<float> global(size_t(n) * dim);
  for (int i = 0; i < n; ++i) {
    const ImageFeatures& f = frames[size_t(i)];
    if (int(f.global.size()) != dim || int(f.patches.size()) + dim != image_dim) {
      return absl::InvalidArgumentError(
          absl::StrCat("frames[", i, "]: features do not have the store's layout"));
    }
    std::copy(f.global.begin(), f.global.end(), global.begin() + ptrdiff_t(i) * dim);
  }
  std::vector<std::vector<Hit>> hits(static_cast<size_t>(n));
  if (k <= 0 || n == 0) return hits;
  auto search = [&](int kk, std::vector<std::vector<Hit>>* out) {
    return search_ ? search_(global.data(), n, kk, o.filter, out, o.search_threads)
                   : store_->Search(global.data(), n, kk, o.filter, out, o.search_threads);
  };
  const calib::ContextGate& gate = calibration_.gate;
  const bool rerank = o.context_gate && gate.enabled && gate.rerank_candidates > k;
  if (!rerank) {
    VICX_RETURN_IF_ERROR(search(k, &hits));
    return hits;
  }
  // One search for the re-ranking's candidates serves every frame: a frame's k nearest are the
  // head of its candidates, and they decide whether the gate trusts it. The frames the gate
  // hands wholly to their references are re-ranked among their candidates. (Searching the k
  // nearest first and the strangers again computed every score twice on an unfamiliar arm,
  // where every frame is a stranger.)
  std::vector<std::vector<Hit>> wide;
  VICX_RETURN_IF_ERROR(search(gate.rerank_candidates, &wide));
  for (int i = 0; i < n; ++i) {
    const std::vector<Hit>& candidates = wide[size_t(i)];
    std::vector<Hit>& fh = hits[size_t(i)];
    fh.assign(candidates.begin(), candidates.begin() + std::min<ptrdiff_t>(k, candidates.size()));
    if (fh.empty() || calib::MeanSimilarity(fh) > gate.zero_similarity) continue;
    fh = calib::ReRank(gate, engine_->meta().layout, *store_, frames[size_t(i)], candidates, k);
  }
  return hits;
}

std::vector<RobotState> Translator::KnnStates(const std::vector<std::vector<Hit>>& hits) const {
  std::vector<RobotState> out;
  std::vector<RobotState> states;
  for (const std::vector<Hit>& fh : hits) {
    states.clear();
    for (const Hit& h : fh) states.push_back(store_->state(h));
    out.push_back(MeanState(states));
  }
  return out;
}

v2t::Window Translator::MakeWindow(const std::vector<ImageFeatures>& frames,
                                   const std::vector<std::vector<Hit>>& hits, int start, int len,
                                   int num_refs) const {
  const int image_dim = engine_->meta().arch.image_dim;
  const StateBounds& bounds = engine_->meta().bounds;
  v2t::Window win;
  win.frames = len;
  win.slots = num_refs;
  win.query.reserve(size_t(len) * image_dim);
  for (int t = 0; t < len; ++t) {
    const ImageFeatures& f = frames[size_t(start + t)];  // its image vector, without a copy
    win.query.insert(win.query.end(), f.patches.begin(), f.patches.end());
    win.query.insert(win.query.end(), f.global.begin(), f.global.end());
  }
  win.ref_image.assign(size_t(len) * num_refs * image_dim, 0.f);
  win.ref_state.assign(size_t(len) * num_refs * kStateDim, 0.f);
  win.num_valid.assign(size_t(len), 0);
  for (int t = 0; t < len && num_refs > 0; ++t) {
    const auto& fh = hits[size_t(start + t)];
    const int valid = std::min<int>(num_refs, int(fh.size()));
    win.num_valid[size_t(t)] = valid;
    for (int j = 0; j < valid; ++j) {
      const size_t slot = size_t(t) * num_refs + size_t(j);
      store_->image_vector(fh[size_t(j)], &win.ref_image[slot * image_dim]);
      const auto s = v2t::NormalizeState(bounds, store_->state(fh[size_t(j)]));
      std::copy(s.begin(), s.end(), win.ref_state.begin() + ptrdiff_t(slot) * kStateDim);
    }
  }
  return win;
}

RobotState Translator::OutputState(const std::vector<float>& blended, int row,
                                   absl::Span<const Hit> refs) const {
  std::array<float, kStateDim> s;
  std::copy(blended.begin() + ptrdiff_t(row) * kStateDim,
            blended.begin() + ptrdiff_t(row + 1) * kStateDim, s.begin());
  RobotState x = v2t::DenormalizeState(engine_->meta().bounds, s);
  const calib::ContextGate& gate = calibration_.gate;
  if (!gate.enabled || refs.empty()) return x;
  // The references' mean, summed as x / n per reference: it rounds differently from MeanState,
  // and the closed loop amplifies rounding, so the gate keeps the arithmetic its thresholds were
  // calibrated and its figures measured with.
  RobotState target{};
  for (const Hit& h : refs) {
    const RobotState r = store_->state(h);
    for (int d = 0; d < kStateDim; ++d) target[d] += r[d] / float(refs.size());
  }
  const double distance = HandDistance(x, target);
  const float w = float(calib::ContextGateWeight(gate, calib::MeanSimilarity(refs), distance));
  for (int d = 0; d < kStateDim; ++d) x[d] = target[d] + w * (x[d] - target[d]);
  return x;
}

void Translator::CheckWindowAgreement(const std::vector<std::pair<int, int>>& spans,
                                      const std::vector<std::vector<Hit>>& hits, int num_refs,
                                      bool apply, std::vector<std::vector<float>>* outputs,
                                      std::vector<double>* medians) const {
  const calib::WindowAgreement& check = calibration_.window;
  if (num_refs <= 0 || (medians == nullptr && !(apply && check.enabled))) return;
  const StateBounds& bounds = engine_->meta().bounds;
  std::vector<RobotState> states;
  for (size_t w = 0; w < spans.size(); ++w) {
    const auto [start, len] = spans[w];
    std::vector<float>& out = (*outputs)[w];
    std::vector<std::optional<RobotState>> means(static_cast<size_t>(len));
    std::vector<double> distances;
    for (int t = 0; t < len; ++t) {
      states.clear();
      for (const Hit& h : ModelRefs(hits[size_t(start + t)], num_refs)) {
        states.push_back(store_->state(h));
      }
      if (states.empty()) continue;
      means[size_t(t)] = MeanState(states);
      std::array<float, kStateDim> row;
      std::copy_n(out.begin() + ptrdiff_t(t) * kStateDim, kStateDim, row.begin());
      distances.push_back(HandDistance(v2t::DenormalizeState(bounds, row), *means[size_t(t)]));
    }
    if (medians != nullptr) medians->push_back(calib::WindowMedianDistance(distances));
    if (!apply || calib::WindowTrusted(check, distances)) continue;
    for (int t = 0; t < len; ++t) {
      if (!means[size_t(t)]) continue;
      const auto row = v2t::NormalizeState(bounds, *means[size_t(t)]);
      std::copy(row.begin(), row.end(), out.begin() + ptrdiff_t(t) * kStateDim);
    }
  }
}

void Translator::ApplyGripperHead(const Image& arm_frame, RobotState* state) const {
  const calib::GripperHead& head = calibration_.gripper;
  if (!head.enabled) return;
  const std::optional<double> opening =
      calib::ReadGripperOpening(head, arm_frame, {(*state)[0], (*state)[1], (*state)[2]});
  if (opening) (*state)[3] = float(*opening);
}

absl::StatusOr<std::unique_ptr<StreamTranslation>> Translator::StartStream(
    const TranslateOptions& options, WindowRunner* runner) const {
  VICX_RETURN_IF_ERROR(CheckOptions(options));
  return std::unique_ptr<StreamTranslation>(new StreamTranslation(*this, options, runner));
}

absl::Status StreamTranslation::RunWindows(std::vector<std::pair<int, int>> spans) {
  std::vector<v2t::Window> windows;
  for (const auto& [start, len] : spans) {
    windows.push_back(t_.MakeWindow(features_, hits_, start, len, o_.num_refs));
  }
  std::vector<std::vector<float>> outputs;
  TranslateTimings unused;
  VICX_RETURN_IF_ERROR(runner_->Run(std::move(windows), &outputs, &unused));
  VICX_RETURN_IF_ERROR(CheckOutputs(spans.size(), outputs.size()));
  t_.CheckWindowAgreement(spans, hits_, o_.num_refs, o_.context_gate, &outputs, nullptr);
  spans_.insert(spans_.end(), spans.begin(), spans.end());
  std::move(outputs.begin(), outputs.end(), std::back_inserter(outputs_));
  return absl::OkStatus();
}

// Frames before `upto` are final: every window that covers them has run.
std::vector<RobotState> StreamTranslation::Emit(int upto) {
  std::vector<RobotState> out;
  if (upto <= emitted_) return out;
  const std::vector<float> blended = v2t::BlendWindows(upto, spans_, outputs_);
  const int gated_refs = o_.context_gate ? o_.num_refs : 0;
  for (int f = emitted_; f < upto; ++f) {
    RobotState state = t_.OutputState(blended, f, ModelRefs(hits_[size_t(f)], gated_refs));
    if (size_t(f) < arm_frames_.size()) {
      t_.ApplyGripperHead(arm_frames_[size_t(f)], &state);
      arm_frames_[size_t(f)] = Image();
    }
    out.push_back(state);
  }
  emitted_ = upto;
  return out;
}

absl::StatusOr<std::vector<RobotState>> StreamTranslation::Push(std::vector<Image> arm_frames) {
  if (closed_) return absl::FailedPreconditionError("the stream translation is closed");
  VICX_RETURN_IF_ERROR(runner_->Alive());
  if (arm_frames.empty()) return std::vector<RobotState>();
  VICX_RETURN_IF_ERROR(CheckFrameCount(features_.size() + arm_frames.size()));
  VICX_ASSIGN_OR_RETURN(EncodedVideo v,
                        t_.Encode(std::move(arm_frames), frames(), o_.encode_threads));
  VICX_ASSIGN_OR_RETURN(std::vector<std::vector<Hit>> hits,
                        t_.Retrieve(v.features, o_.num_refs, o_));
  std::move(v.features.begin(), v.features.end(), std::back_inserter(features_));
  std::move(hits.begin(), hits.end(), std::back_inserter(hits_));
  // Kept only when the gripper head reads them (Encode keeps them then).
  if (!v.arm_frames.empty()) {
    arm_frames_.resize(size_t(frames()) - v.arm_frames.size());
    std::move(v.arm_frames.begin(), v.arm_frames.end(), std::back_inserter(arm_frames_));
  }
  // A window starting at s is one of WindowSpans' full windows once frames beyond s + window
  // have arrived; run those, then emit what they made final.
  const int window = t_.engine().meta().arch.window, stride = window - o_.overlap;
  std::vector<std::pair<int, int>> todo;
  for (int s = int(spans_.size()) * stride; s + window < frames(); s += stride) {
    todo.push_back({s, window});
  }
  if (todo.empty()) return std::vector<RobotState>();
  VICX_RETURN_IF_ERROR(RunWindows(std::move(todo)));
  // The newest window's first frame is final too: the tail window starts after it.
  return Emit(spans_.back().first + 1);
}

absl::StatusOr<std::vector<RobotState>> StreamTranslation::Close() {
  if (closed_) return absl::FailedPreconditionError("the stream translation is closed");
  closed_ = true;
  const int n = frames();
  if (n == 0) return absl::InvalidArgumentError("frames: the stream carried no frames");
  VICX_RETURN_IF_ERROR(runner_->Alive());
  const auto all = v2t::WindowSpans(n, t_.engine().meta().arch.window, o_.overlap);
  VICX_RETURN_IF_ERROR(RunWindows({all.begin() + ptrdiff_t(spans_.size()), all.end()}));
  return Emit(n);
}

}  // namespace vicx
