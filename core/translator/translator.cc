#include "core/translator/translator.h"

#include <algorithm>
#include <chrono>
#include <optional>
#include <set>

#include <spdlog/spdlog.h>
#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/base/status_macros.h"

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

using CellGrid = Eigen::Array<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Coverages with negatives as 0 (an expression over the caller's data).
auto Positive(absl::Span<const float> v) {
  return Eigen::Map<const Eigen::ArrayXf>(v.data(), Eigen::Index(v.size())).max(0.0f);
}

// The re-ranking's two scores of one frame against many candidates (200 per frame): what
// depends on the frame alone, its coverage total and its sub-cell layout, is computed once, and
// the candidates' buffers are reused. CoverageOverlap and CoverageSpill are its one-pair forms.
// Eigen's array expressions vectorise the clamps and the sums; a plain loop did not (a branch
// per clamp, and Span's operator[] is bounds-checked in Debian's Abseil) and was a seventh of a
// request's time.
class CoverageScorer {
 public:
  // grid_h = grid_w = 0: overlap only (the spill is then 0).
  CoverageScorer(absl::Span<const float> query, int grid_h, int grid_w)
      : query_(query),
        query_total_(Positive(query).sum()),
        gh_(std::max(grid_h, 0)),
        gw_(std::max(grid_w, 0)),
        n_(size_t(gh_) * size_t(gw_) * 4) {
    if (n_ == 0 || query.size() != n_) return;
    SubCells(query, &q_);
    spill_total_ = q_.sum();
  }

  double Overlap(absl::Span<const float> ref) const {
    // Over the common length; the frame's total is the cached one when that is all of it.
    const size_t n = std::min(query_.size(), ref.size());
    const auto x = Positive(query_.first(n));
    const auto y = Positive(ref.first(n));
    const double both = x.min(y).sum();
    const float query_total = n == query_.size() ? query_total_ : x.sum();
    const double lesser = std::min(query_total, y.sum());
    return lesser > 0 ? both / lesser : 0.0;
  }

  double Spill(absl::Span<const float> ref) {
    if (!(spill_total_ > 0) || ref.size() != n_) return 0.0;
    SubCells(ref, &r_);
    // Grown by one cell: each cell the largest of its 3 x 3 neighbourhood (rows, then columns).
    const Eigen::Index h = r_.rows(), w = r_.cols();
    rows_ = r_;
    if (w > 1) {
      rows_.rightCols(w - 1) = rows_.rightCols(w - 1).max(r_.leftCols(w - 1));
      rows_.leftCols(w - 1) = rows_.leftCols(w - 1).max(r_.rightCols(w - 1));
    }
    grown_ = rows_;
    if (h > 1) {
      grown_.bottomRows(h - 1) = grown_.bottomRows(h - 1).max(rows_.topRows(h - 1));
      grown_.topRows(h - 1) = grown_.topRows(h - 1).max(rows_.bottomRows(h - 1));
    }
    return (q_ - grown_).max(0.f).sum() / spill_total_;
  }

 private:
  // A silhouette patch grid as its grid of 2 x 2 sub-cells, negatives as 0: patch (y, x) holds
  // cells (2y, 2x), (2y, 2x + 1) in its first two values and the row below in its last two.
  void SubCells(absl::Span<const float> patches, CellGrid* g) const {
    g->resize(2 * gh_, 2 * gw_);
    const float* p = patches.data();
    for (int y = 0; y < gh_; ++y) {
      float* top = g->row(2 * y).data();
      float* bottom = g->row(2 * y + 1).data();
      for (int x = 0; x < gw_; ++x, p += 4) {
        top[2 * x] = std::max(p[0], 0.f);
        top[2 * x + 1] = std::max(p[1], 0.f);
        bottom[2 * x] = std::max(p[2], 0.f);
        bottom[2 * x + 1] = std::max(p[3], 0.f);
      }
    }
  }

  absl::Span<const float> query_;
  float query_total_;
  int gh_, gw_;
  size_t n_;
  CellGrid q_, r_, rows_, grown_;
  double spill_total_ = 0;
};

// The gate re-ranks on arm masks where the store keeps them (v2t::ContextGate::rerank_mask_grow).
bool ReRanksOnMasks(const v2t::ContextGate& g) {
  return g.enabled && g.rerank_candidates > 0 && g.rerank_mask_grow > 0;
}

}  // namespace

std::vector<float> ImageVector(const ImageFeatures& f) {
  std::vector<float> v(f.patches);
  v.insert(v.end(), f.global.begin(), f.global.end());
  return v;
}

double MeanSimilarity(absl::Span<const Hit> refs) {
  double s = 0;
  for (const Hit& h : refs) s += double(h.score);
  return refs.empty() ? 0.0 : s / double(refs.size());
}

double CoverageOverlap(absl::Span<const float> a, absl::Span<const float> b) {
  return CoverageScorer(a, 0, 0).Overlap(b);
}

double CoverageSpill(absl::Span<const float> query, absl::Span<const float> ref, int grid_h,
                     int grid_w) {
  return CoverageScorer(query, grid_h, grid_w).Spill(ref);
}

absl::Span<const Hit> ModelRefs(const std::vector<Hit>& hits, int num_refs) {
  return absl::MakeConstSpan(hits).first(std::min(hits.size(), size_t(std::max(num_refs, 0))));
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
  t->search_ = std::move(search);
  VICX_ASSIGN_OR_RETURN(t->encoder_, MakeEncoderFor(store->encoder_id()));
  if (ReRanksOnMasks(m.gate) && store->mask_width() == 0) {
    spdlog::warn(
        "the model's context gate re-ranks on arm masks, which the reference store does not "
        "keep; it re-ranks on the patch grids instead (rebuild the store with `vicx index "
        "build` to get them)");
  }
  return t;
}

bool Translator::uses_masks() const {
  return ReRanksOnMasks(engine_->meta().gate) && store_->mask_width() > 0;
}

absl::StatusOr<LoadedTranslator> LoadTranslator(const std::string& model_dir,
                                                const std::string& store_dir) {
  LoadedTranslator t;
  VICX_ASSIGN_OR_RETURN(t.store, ReferenceStore::Open(store_dir, /*verify_checksums=*/true));
  VICX_ASSIGN_OR_RETURN(t.engine, v2t::Engine::Load(model_dir, t.store->encoder_id()));
  VICX_ASSIGN_OR_RETURN(t.translator, Translator::Create(t.store.get(), t.engine.get()));
  return t;
}

absl::StatusOr<std::vector<ImageFeatures>> Translator::Encode(
    const std::vector<Image>& arm_frames) const {
  VICX_RETURN_IF_ERROR(CheckFrameCount(arm_frames.size()));
  std::vector<ImageFeatures> feats(arm_frames.size());
  for (size_t i = 0; i < arm_frames.size(); ++i) {
    if (absl::Status st = encoder_->Encode(arm_frames[i], &feats[i]); !st.ok()) {
      return absl::Status(st.code(), absl::StrCat("frames[", i, "]: ", st.message()));
    }
    if (uses_masks()) {
      auto mask = MakeArmMask(arm_frames[i], store_->mask_width(), store_->mask_height());
      if (!mask.ok()) {
        return absl::Status(mask.status().code(),
                            absl::StrCat("frames[", i, "]: ", mask.status().message()));
      }
      feats[i].arm_mask = *std::move(mask);
    }
  }
  return feats;
}

absl::StatusOr<Translation> Translator::Translate(const std::vector<Image>& arm_frames,
                                                  const TranslateOptions& options) const {
  const auto t0 = std::chrono::steady_clock::now();
  VICX_ASSIGN_OR_RETURN(std::vector<ImageFeatures> feats, Encode(arm_frames));
  const double encode_ms = MsSince(t0);
  VICX_ASSIGN_OR_RETURN(Translation out, TranslateFeatures(feats, options));
  out.timings.encode_ms = encode_ms;
  ApplyGripperHead(arm_frames, &out.states);
  return out;
}

absl::StatusOr<Translation> Translator::TranslateFeatures(const std::vector<ImageFeatures>& frames,
                                                          const TranslateOptions& o) const {
  VICX_ASSIGN_OR_RETURN(PreparedVideo p, Prepare(frames, o));
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::vector<float>> outputs;
  VICX_RETURN_IF_ERROR(engine_->Forward(p.windows, &outputs));
  p.timings.model_ms = MsSince(t0);
  return Finish(std::move(p), outputs, o.keep_refs);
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

absl::Status Translator::Retrieve(const std::vector<ImageFeatures>& frames, int k,
                                  const TranslateOptions& o,
                                  std::vector<std::vector<Hit>>* hits) const {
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
  hits->assign(size_t(n), {});
  if (k <= 0 || n == 0) return absl::OkStatus();
  auto search = [&](const float* q, int nq, int kk, std::vector<std::vector<Hit>>* out) {
    return search_ ? search_(q, nq, kk, o.filter, out, o.search_threads)
                   : store_->Search(q, nq, kk, o.filter, out, o.search_threads);
  };
  const v2t::ContextGate& gate = engine_->meta().gate;
  const v2t::ImageLayout& layout = engine_->meta().layout;
  const bool rerank = o.context_gate && gate.enabled && gate.rerank_candidates > k;
  if (!rerank) return search(global.data(), n, k, hits);

  // One search for the re-ranking's candidates serves every frame: a frame's k nearest are the
  // head of its candidates, and they decide whether the gate trusts it. The frames the gate
  // hands wholly to their references keep instead the candidates whose coverage overlaps theirs
  // best, less the weighted spill of theirs beyond the candidate's. (Searching the k nearest first
  // and the strangers again computed every score twice on an unfamiliar arm, where every frame is a
  // stranger.)
  std::vector<std::vector<Hit>> wide;
  VICX_RETURN_IF_ERROR(search(global.data(), n, gate.rerank_candidates, &wide));
  // Frames were checked above to have the store's patch length.
  std::vector<float> ref(static_cast<size_t>(store_->patch_dim()));
  std::vector<std::pair<double, Hit>> ranked;
  // Frames without a mask on the store's grid (features encoded elsewhere) use the patch grids.
  const bool masks = uses_masks();
  for (int i = 0; i < n; ++i) {
    const std::vector<Hit>& candidates = wide[size_t(i)];
    std::vector<Hit>& fh = (*hits)[size_t(i)];
    fh.assign(candidates.begin(), candidates.begin() + std::min<ptrdiff_t>(k, candidates.size()));
    if (fh.empty() || MeanSimilarity(fh) > gate.zero_similarity) continue;
    const ImageFeatures& f = frames[size_t(i)];
    const bool spill = gate.rerank_spill_weight > 0;
    ranked.clear();
    // Each candidate's overlap less the weighted spill, on what `read` gives of it.
    auto score_all = [&](auto& scorer, auto read) {
      for (const Hit& h : candidates) {
        const auto r = read(h);
        double score = scorer.Overlap(r);
        if (spill) score -= gate.rerank_spill_weight * scorer.Spill(r);
        ranked.push_back({score, h});
      }
    };
    if (masks && f.arm_mask.width == store_->mask_width() &&
        f.arm_mask.height == store_->mask_height() &&
        f.arm_mask.bits.size() == ArmMaskWords(f.arm_mask.width, f.arm_mask.height)) {
      ArmMaskScorer scorer(f.arm_mask, gate.rerank_mask_grow);
      score_all(scorer, [&](const Hit& h) { return store_->mask(h); });
    } else {
      CoverageScorer scorer(f.patches, spill ? layout.grid_h : 0, spill ? layout.grid_w : 0);
      score_all(scorer, [&](const Hit& h) {
        store_->patches(h, ref.data());
        return absl::Span<const float>(ref);
      });
    }
    // Stable: equal scores keep their cosine order.
    std::stable_sort(ranked.begin(), ranked.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });
    for (size_t j = 0; j < fh.size(); ++j) fh[j] = ranked[j].second;
  }
  return absl::OkStatus();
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

absl::StatusOr<PreparedVideo> Translator::Prepare(const std::vector<ImageFeatures>& frames,
                                                  const TranslateOptions& o) const {
  VICX_RETURN_IF_ERROR(CheckFrameCount(frames.size()));
  VICX_RETURN_IF_ERROR(CheckOptions(o));
  const v2t::Architecture& arch = engine_->meta().arch;
  PreparedVideo p;
  p.num_frames = int(frames.size());
  p.num_refs = o.num_refs;
  p.context_gate = o.context_gate;
  // N = 0 needs no search, unless the caller wants references back (then max_refs of them).
  const int k = o.num_refs > 0 ? o.num_refs : (o.keep_refs ? arch.max_refs : 0);
  const auto t0 = std::chrono::steady_clock::now();
  VICX_RETURN_IF_ERROR(Retrieve(frames, k, o, &p.hits));
  p.timings.retrieve_ms = MsSince(t0);
  p.spans = v2t::WindowSpans(p.num_frames, arch.window, o.overlap);
  for (const auto& [start, len] : p.spans) {
    p.windows.push_back(MakeWindow(frames, p.hits, start, len, o.num_refs));
  }
  return p;
}

RobotState Translator::OutputState(const std::vector<float>& blended, int row,
                                   absl::Span<const Hit> refs) const {
  std::array<float, kStateDim> s;
  std::copy(blended.begin() + ptrdiff_t(row) * kStateDim,
            blended.begin() + ptrdiff_t(row + 1) * kStateDim, s.begin());
  RobotState x = v2t::DenormalizeState(engine_->meta().bounds, s);
  const v2t::ContextGate& gate = engine_->meta().gate;
  if (!gate.enabled || refs.empty()) return x;
  const float w = float(v2t::ContextGateWeight(gate, MeanSimilarity(refs)));
  const RobotState knn = MeanState(refs);
  for (int d = 0; d < kStateDim; ++d) x[d] = knn[d] + w * (x[d] - knn[d]);
  return x;
}

void Translator::ApplyGripperHead(const Image& arm_frame, RobotState* state) const {
  const v2t::GripperHead& head = engine_->meta().gripper;
  if (!head.enabled) return;
  const std::optional<double> opening =
      v2t::ReadGripperOpening(head, arm_frame, {(*state)[0], (*state)[1], (*state)[2]});
  if (opening) (*state)[3] = float(*opening);
}

void Translator::ApplyGripperHead(const std::vector<Image>& arm_frames,
                                  std::vector<RobotState>* states) const {
  if (!has_gripper_head()) return;
  const size_t n = std::min(arm_frames.size(), states->size());
  for (size_t i = 0; i < n; ++i) ApplyGripperHead(arm_frames[i], &(*states)[i]);
}

RobotState Translator::MeanState(absl::Span<const Hit> hits) const {
  RobotState mean{};
  for (const Hit& h : hits) {
    const RobotState r = store_->state(h);
    for (int d = 0; d < kStateDim; ++d) mean[d] += r[d] / float(hits.size());
  }
  return mean;
}

Translation Translator::Finish(PreparedVideo p, const std::vector<std::vector<float>>& outputs,
                               bool keep_refs) const {
  const int n = p.num_frames;
  const std::vector<float> blended = v2t::BlendWindows(n, p.spans, outputs);
  Translation out;
  out.timings = p.timings;
  out.states.resize(size_t(n));
  out.knn_states.resize(size_t(n));
  for (int i = 0; i < n; ++i) {
    out.states[size_t(i)] =
        OutputState(blended, i, ModelRefs(p.hits[size_t(i)], p.context_gate ? p.num_refs : 0));
    out.knn_states[size_t(i)] = MeanState(p.hits[size_t(i)]);
  }
  if (keep_refs) out.refs = std::move(p.hits);
  return out;
}

}  // namespace vicx
