#include "core/translator.h"

#include <chrono>

#include "absl/strings/str_cat.h"
#include "core/status_macros.h"

namespace vicx {
namespace {

// A video longer than this is almost certainly a client bug; it also bounds request memory.
constexpr int kMaxVideoFrames = 4096;

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

std::vector<float> ImageVector(const ImageFeatures& f) {
  std::vector<float> v(f.patches);
  v.insert(v.end(), f.global.begin(), f.global.end());
  return v;
}

absl::StatusOr<std::unique_ptr<Translator>> Translator::Create(const ReferenceStore* store,
                                                               const v2t::Engine* engine) {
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
  std::unique_ptr<Translator> t(new Translator());
  t->store_ = store;
  t->engine_ = engine;
  VICX_ASSIGN_OR_RETURN(t->encoder_, MakeEncoderFor(store->encoder_id()));
  return t;
}

absl::StatusOr<Translation> Translator::Translate(const std::vector<Image>& arm_frames,
                                                  const TranslateOptions& options) const {
  if (arm_frames.empty()) return absl::InvalidArgumentError("frames: the video has no frames");
  if (int(arm_frames.size()) > kMaxVideoFrames) {
    return absl::InvalidArgumentError(
        absl::StrCat("frames: ", arm_frames.size(), " frames, at most ", kMaxVideoFrames));
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<ImageFeatures> feats(arm_frames.size());
  for (size_t i = 0; i < arm_frames.size(); ++i) {
    if (absl::Status st = encoder_->Encode(arm_frames[i], &feats[i]); !st.ok()) {
      return absl::Status(st.code(), absl::StrCat("frames[", i, "]: ", st.message()));
    }
  }
  const double encode_ms = MsSince(t0);
  VICX_ASSIGN_OR_RETURN(Translation out, TranslateFeatures(feats, options));
  out.timings.encode_ms = encode_ms;
  return out;
}

absl::StatusOr<Translation> Translator::TranslateFeatures(const std::vector<ImageFeatures>& frames,
                                                          const TranslateOptions& o) const {
  const v2t::Architecture& arch = engine_->meta().arch;
  const int n = int(frames.size());
  if (n == 0) return absl::InvalidArgumentError("frames: the video has no frames");
  if (n > kMaxVideoFrames) {
    return absl::InvalidArgumentError(
        absl::StrCat("frames: ", n, " frames, at most ", kMaxVideoFrames));
  }
  if (o.num_refs < 0 || o.num_refs > arch.max_refs) {
    return absl::InvalidArgumentError(absl::StrCat("num_refs: ", o.num_refs,
                                                   " is outside 0..", arch.max_refs,
                                                   " (the model's context size)"));
  }
  if (o.overlap < 0 || o.overlap >= arch.window) {
    return absl::InvalidArgumentError(
        absl::StrCat("overlap: must be within 0..", arch.window - 1));
  }
  const int dim = store_->dim(), image_dim = arch.image_dim;
  std::vector<float> global(size_t(n) * dim);
  std::vector<float> query(size_t(n) * image_dim);
  for (int i = 0; i < n; ++i) {
    const ImageFeatures& f = frames[size_t(i)];
    if (int(f.global.size()) != dim || int(f.patches.size()) + dim != image_dim) {
      return absl::InvalidArgumentError(
          absl::StrCat("frames[", i, "]: features do not have the store's layout"));
    }
    std::copy(f.global.begin(), f.global.end(), global.begin() + ptrdiff_t(i) * dim);
    std::copy(f.patches.begin(), f.patches.end(), query.begin() + ptrdiff_t(i) * image_dim);
    std::copy(f.global.begin(), f.global.end(),
              query.begin() + ptrdiff_t(i) * image_dim + ptrdiff_t(f.patches.size()));
  }

  Translation out;
  // N = 0 needs no search, unless the caller wants references back (then max_refs of them).
  const int k = o.num_refs > 0 ? o.num_refs : (o.keep_refs ? arch.max_refs : 0);
  std::vector<std::vector<Hit>> hits(static_cast<size_t>(n));
  auto t0 = std::chrono::steady_clock::now();
  if (k > 0) {
    VICX_RETURN_IF_ERROR(store_->Search(global.data(), n, k, o.filter, &hits, o.search_threads));
  }
  out.timings.retrieve_ms = MsSince(t0);

  const StateBounds& bounds = engine_->meta().bounds;
  t0 = std::chrono::steady_clock::now();
  const auto spans = v2t::WindowSpans(n, arch.window, o.overlap);
  std::vector<v2t::Window> windows(spans.size());
  for (size_t w = 0; w < spans.size(); ++w) {
    const auto [start, len] = spans[w];
    v2t::Window& win = windows[w];
    win.frames = len;
    win.slots = o.num_refs;
    win.query.assign(query.begin() + ptrdiff_t(start) * image_dim,
                     query.begin() + ptrdiff_t(start + len) * image_dim);
    win.ref_image.assign(size_t(len) * o.num_refs * image_dim, 0.f);
    win.ref_state.assign(size_t(len) * o.num_refs * kStateDim, 0.f);
    win.num_valid.assign(size_t(len), 0);
    for (int t = 0; t < len && o.num_refs > 0; ++t) {
      const auto& fh = hits[size_t(start + t)];
      const int valid = std::min<int>(o.num_refs, int(fh.size()));
      win.num_valid[size_t(t)] = valid;
      for (int j = 0; j < valid; ++j) {
        const size_t slot = size_t(t) * o.num_refs + size_t(j);
        store_->image_vector(fh[size_t(j)], &win.ref_image[slot * image_dim]);
        const auto s = v2t::NormalizeState(bounds, store_->state(fh[size_t(j)]));
        std::copy(s.begin(), s.end(), win.ref_state.begin() + ptrdiff_t(slot) * kStateDim);
      }
    }
  }
  std::vector<std::vector<float>> outputs;
  VICX_RETURN_IF_ERROR(engine_->Forward(windows, &outputs));
  const std::vector<float> blended = v2t::BlendWindows(n, spans, outputs);
  out.timings.model_ms = MsSince(t0);

  out.states.resize(size_t(n));
  out.knn_states.resize(size_t(n));
  for (int i = 0; i < n; ++i) {
    std::array<float, kStateDim> s;
    std::copy(blended.begin() + ptrdiff_t(i) * kStateDim,
              blended.begin() + ptrdiff_t(i + 1) * kStateDim, s.begin());
    out.states[size_t(i)] = v2t::DenormalizeState(bounds, s);
    RobotState mean{};
    for (const Hit& h : hits[size_t(i)]) {
      const RobotState r = store_->state(h);
      for (int d = 0; d < kStateDim; ++d) mean[d] += r[d] / float(hits[size_t(i)].size());
    }
    out.knn_states[size_t(i)] = mean;
  }
  if (o.keep_refs) out.refs = std::move(hits);
  return out;
}

}  // namespace vicx
