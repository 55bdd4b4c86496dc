#include "core/v2t/engine.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <spdlog/spdlog.h>
#include <Eigen/Core>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/base/file_util.h"
#include "core/base/sha256.h"
#include "core/base/status_macros.h"
#include "core/linalg/kernels.h"

namespace vicx::v2t {
namespace {

using linalg::ActiveKernelSet;
using linalg::ApplyLinear;
using linalg::GeluInPlace;
using linalg::LinearMode;
using linalg::PackedLinear;
using linalg::PackLinear;

// Row-major throughout so that a token is a contiguous row, as in the weights file.
using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Vec = Eigen::Matrix<float, 1, Eigen::Dynamic>;

struct Norm {
  Vec w, b;
};

struct Block {
  Norm ln1, ln2;
  PackedLinear qkv, out, fc1, fc2;
};

// A run of consecutive rows that attend to one another: one frame's references, one window.
struct Group {
  int begin = 0, count = 0;
};

std::string ShapeString(const std::vector<int64_t>& shape) {
  return absl::StrCat("[", absl::StrJoin(shape, ", "), "]");
}

double RopeAngle(int pos, int i, int head_dim, double base) {
  return double(pos) * std::pow(base, -2.0 * double(i) / double(head_dim));
}

}  // namespace

namespace internal {

struct EngineWeights {
  PackedLinear query_proj, ref_proj, state_proj;
  std::vector<Block> ref_blocks, temp_blocks;
  Norm ref_norm, temp_norm;
  // fuse.weight [d, 2d] split at column d, so the e_q half (with the bias) is applied once per
  // window and the z half (no bias) every round.
  PackedLinear fuse_e, fuse_z;
  PackedLinear decoder;
  // cos / sin of theta_i for every position a window can use: [max_pos + 1, head_dim / 2].
  Mat rope_cos, rope_sin;
  int heads = 0, head_dim = 0;
  float ln_eps = 0;
};

}  // namespace internal

namespace {

using Weights = internal::EngineWeights;

// ---------------------------------------------------------------------------------------------
// Layers

Mat Apply(const PackedLinear& l, const Mat& x) {
  Mat y(x.rows(), l.out);
  ApplyLinear(l, x.data(), int(x.rows()), int(x.cols()), y.data(), int(y.cols()),
              LinearMode::kStore);
  return y;
}

// *y += l(x): the residual connections and the per-round half of fuse.
void ApplyAdd(const PackedLinear& l, const Mat& x, Mat* y) {
  ApplyLinear(l, x.data(), int(x.rows()), int(x.cols()), y->data(), int(y->cols()),
              LinearMode::kAccumulate);
}

Mat LayerNorm(const Norm& n, const Mat& x, float eps) {
  Mat y(x.rows(), x.cols());
  const float inv_cols = 1.0f / float(x.cols());
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    const float mean = x.row(r).sum() * inv_cols;
    auto c = y.row(r).array();  // the centred row, then the result, in place: no temporary
    c = x.row(r).array() - mean;
    const float inv_std = 1.0f / std::sqrt(c.square().sum() * inv_cols + eps);
    c = (c * inv_std) * n.w.array() + n.b.array();
  }
  return y;
}

// Softmax over the first `n` entries of `s`, in place (max subtracted for range).
void SoftmaxInPlace(float* s, int n) {
  float m = s[0];
  for (int i = 1; i < n; ++i) m = std::max(m, s[i]);
  float sum = 0;
  for (int i = 0; i < n; ++i) {
    s[i] = std::exp(s[i] - m);
    sum += s[i];
  }
  const float inv = 1.0f / sum;
  for (int i = 0; i < n; ++i) s[i] *= inv;
}

void SoftmaxRows(Mat* s) {
  for (Eigen::Index r = 0; r < s->rows(); ++r) SoftmaxInPlace(s->row(r).data(), int(s->cols()));
}

// Rotates columns [col0, col0 + d) of every row (all heads) by the row's position.
void RopeInPlace(const Weights& w, const std::vector<int>& pos, int col0, Mat* x) {
  const int hd = w.head_dim, half = hd / 2;
  for (Eigen::Index r = 0; r < x->rows(); ++r) {
    const float* c = w.rope_cos.row(pos[size_t(r)]).data();
    const float* s = w.rope_sin.row(pos[size_t(r)]).data();
    for (int h = 0; h < w.heads; ++h) {
      float* v = x->row(r).data() + col0 + h * hd;
      for (int i = 0; i < half; ++i) {
        const float a = v[i], b = v[i + half];
        v[i] = a * c[i] - b * s[i];
        v[i + half] = a * s[i] + b * c[i];
      }
    }
  }
}

// Full attention within each group of rows of a fused [rows, 3d] Q|K|V matrix (RoPE applied).
Mat GroupAttention(const Weights& w, const Mat& qkv, const std::vector<Group>& groups) {
  const int d = w.heads * w.head_dim, hd = w.head_dim;
  const float scale = 1.0f / std::sqrt(float(hd));
  Mat out(qkv.rows(), d);
  Mat s;
  for (const Group& g : groups) {
    if (g.count == 0) continue;
    for (int h = 0; h < w.heads; ++h) {
      const auto q = qkv.block(g.begin, h * hd, g.count, hd);
      const auto k = qkv.block(g.begin, d + h * hd, g.count, hd);
      const auto v = qkv.block(g.begin, 2 * d + h * hd, g.count, hd);
      s.noalias() = (q * k.transpose()) * scale;
      SoftmaxRows(&s);
      out.block(g.begin, h * hd, g.count, hd).noalias() = s * v;
    }
  }
  return out;
}

// x += fc2(GELU(fc1(ln2(x)))): the second half of every block.
void MlpResidual(const Block& b, float eps, Mat* x) {
  Mat hidden = Apply(b.fc1, LayerNorm(b.ln2, *x, eps));
  GeluInPlace(hidden.data(), size_t(hidden.size()));
  ApplyAdd(b.fc2, hidden, x);
}

// ---------------------------------------------------------------------------------------------
// Reference stream: runs once per window. Token = one valid reference of one frame; it attends
// to itself and the other valid references of its frame (never the query), at set positions
// slot + 1. Keeps each layer's keys (after RoPE) and values for the query.

struct RefCache {
  std::vector<Mat> k, v;  // per ref layer, [R, d]
};

RefCache RunReferenceStream(const Weights& w, Mat x, const std::vector<int>& pos,
                            const std::vector<Group>& frames) {
  const int d = w.heads * w.head_dim;
  const size_t layers = w.ref_blocks.size();
  RefCache cache;
  cache.k.resize(layers);
  cache.v.resize(layers);
  for (size_t l = 0; l < layers; ++l) {
    const Block& b = w.ref_blocks[l];
    Mat qkv = Apply(b.qkv, LayerNorm(b.ln1, x, w.ln_eps));
    RopeInPlace(w, pos, d, &qkv);  // K
    cache.k[l] = qkv.middleCols(d, d);
    cache.v[l] = qkv.rightCols(d);
    // After the last layer only the query's token is read, so its keys/values suffice.
    if (l + 1 == layers) break;
    RopeInPlace(w, pos, 0, &qkv);  // Q
    const Mat attn = GroupAttention(w, qkv, frames);
    ApplyAdd(b.out, attn, &x);
    MlpResidual(b, w.ln_eps, &x);
  }
  return cache;
}

// ---------------------------------------------------------------------------------------------
// Query side of one reference block. Each frame's query (position 0, where RoPE is the
// identity) attends to itself and its frame's valid references, through their cached K/V.

void QueryRefBlock(const Weights& w, const Block& b, const Mat& ref_k, const Mat& ref_v,
                   const std::vector<Group>& frames, Mat* x) {
  const int d = w.heads * w.head_dim, hd = w.head_dim;
  const float scale = 1.0f / std::sqrt(float(hd));
  const Mat qkv = Apply(b.qkv, LayerNorm(b.ln1, *x, w.ln_eps));
  Mat attn(x->rows(), d);
  std::vector<float> p;
  for (Eigen::Index f = 0; f < x->rows(); ++f) {
    const Group& g = frames[size_t(f)];
    p.resize(size_t(g.count) + 1);
    for (int h = 0; h < w.heads; ++h) {
      const auto q = qkv.row(f).segment(h * hd, hd);
      const auto k_self = qkv.row(f).segment(d + h * hd, hd);
      const auto v_self = qkv.row(f).segment(2 * d + h * hd, hd);
      p[0] = q.dot(k_self) * scale;
      for (int j = 0; j < g.count; ++j) {
        p[size_t(j) + 1] = q.dot(ref_k.row(g.begin + j).segment(h * hd, hd)) * scale;
      }
      SoftmaxInPlace(p.data(), g.count + 1);
      auto o = attn.row(f).segment(h * hd, hd);
      o = p[0] * v_self;
      for (int j = 0; j < g.count; ++j) {
        o += p[size_t(j) + 1] * ref_v.row(g.begin + j).segment(h * hd, hd);
      }
    }
  }
  ApplyAdd(b.out, attn, x);
  MlpResidual(b, w.ln_eps, x);
}

// One temporal block: every frame of a window attends to every frame of it, at time positions.
void TemporalBlock(const Weights& w, const Block& b, const std::vector<int>& pos,
                   const std::vector<Group>& windows, Mat* x) {
  Mat qkv = Apply(b.qkv, LayerNorm(b.ln1, *x, w.ln_eps));
  const int d = w.heads * w.head_dim;
  RopeInPlace(w, pos, 0, &qkv);
  RopeInPlace(w, pos, d, &qkv);
  const Mat attn = GroupAttention(w, qkv, windows);
  ApplyAdd(b.out, attn, x);
  MlpResidual(b, w.ln_eps, x);
}

// ---------------------------------------------------------------------------------------------
// Loading

absl::Status ValidateWindow(const Architecture& a, const Window& win, size_t index) {
  const std::string where = absl::StrCat("window ", index, ": ");
  auto bad = [&](const std::string& what) { return absl::InvalidArgumentError(where + what); };
  if (win.frames < 1 || win.frames > a.window) {
    return bad(absl::StrCat("'frames' = ", win.frames, " is outside 1..", a.window));
  }
  if (win.slots < 0 || win.slots > a.max_refs) {
    return bad(absl::StrCat("'slots' = ", win.slots, " is outside 0..", a.max_refs));
  }
  const size_t t = size_t(win.frames), n = size_t(win.slots), dim = size_t(a.image_dim);
  if (win.query.size() != t * dim) {
    return bad(absl::StrCat("'query' has ", win.query.size(), " values, expected frames x ",
                            "image_dim = ", t * dim));
  }
  if (win.ref_image.size() != t * n * dim) {
    return bad(absl::StrCat("'ref_image' has ", win.ref_image.size(),
                            " values, expected frames x slots x image_dim = ", t * n * dim));
  }
  if (win.ref_state.size() != t * n * kStateDim) {
    return bad(absl::StrCat("'ref_state' has ", win.ref_state.size(),
                            " values, expected frames x slots x 4 = ", t * n * kStateDim));
  }
  if (win.num_valid.size() != t) {
    return bad(absl::StrCat("'num_valid' has ", win.num_valid.size(), " values, expected ", t));
  }
  for (size_t i = 0; i < t; ++i) {
    if (win.num_valid[i] < 0 || win.num_valid[i] > win.slots) {
      return bad(absl::StrCat("'num_valid'[", i, "] = ", win.num_valid[i], " is outside 0..",
                              win.slots, " (slots)"));
    }
  }
  return absl::OkStatus();
}

Vec ToVec(const NamedTensor& t) {
  return Eigen::Map<const Vec>(t.data.data(), Eigen::Index(t.data.size()));
}

}  // namespace

Engine::Engine(ModelMeta meta, std::unique_ptr<const Weights> w)
    : meta_(std::move(meta)), w_(std::move(w)) {}

Engine::~Engine() = default;

absl::StatusOr<std::unique_ptr<Engine>> Engine::FromTensors(
    const ModelMeta& meta, const std::vector<NamedTensor>& tensors) {
  VICX_RETURN_IF_ERROR(ValidateModelMeta(meta));
  const Architecture& a = meta.arch;

  // Exactly the doc's tensor set, each with its shape.
  std::map<std::string, const NamedTensor*> by_name;
  for (const NamedTensor& t : tensors) {
    if (!by_name.emplace(t.name, &t).second) {
      return absl::InvalidArgumentError(absl::StrCat("tensor '", t.name, "' appears twice"));
    }
  }
  const auto expected = ExpectedTensors(a);
  for (const auto& [name, shape] : expected) {
    const auto it = by_name.find(name);
    if (it == by_name.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat("missing tensor '", name, "' (shape ", ShapeString(shape), ")"));
    }
    const NamedTensor& t = *it->second;
    if (t.shape != shape) {
      return absl::InvalidArgumentError(absl::StrCat("tensor '", name, "' has shape ",
                                                     ShapeString(t.shape), ", expected ",
                                                     ShapeString(shape)));
    }
    int64_t count = 1;
    for (int64_t dim : shape) count *= dim;
    if (t.data.size() != uint64_t(count)) {
      return absl::InvalidArgumentError(absl::StrCat("tensor '", name, "' holds ", t.data.size(),
                                                     " values, its shape needs ", count));
    }
  }
  if (by_name.size() != expected.size()) {
    for (const auto& [name, t] : by_name) {
      const bool known =
          std::binary_search(expected.begin(), expected.end(), std::pair(name, t->shape),
                             [](const auto& x, const auto& y) { return x.first < y.first; });
      if (!known) {
        return absl::InvalidArgumentError(
            absl::StrCat("unexpected tensor '", name, "' (the architecture has no such weight)"));
      }
    }
  }

  auto w = std::make_unique<Weights>();
  auto vec = [&](const std::string& n) { return ToVec(*by_name.at(n)); };
  auto linear = [&](const std::string& n) {
    const NamedTensor& weight = *by_name.at(n + ".weight");  // [out, in]
    const int out = int(weight.shape[0]), in = int(weight.shape[1]);
    return PackLinear(weight.data.data(), in, by_name.at(n + ".bias")->data.data(), out, in);
  };
  auto norm = [&](const std::string& n) { return Norm{vec(n + ".weight"), vec(n + ".bias")}; };
  auto block = [&](const std::string& p) {
    return Block{norm(p + "ln1"),        norm(p + "ln2"),       linear(p + "attn.qkv"),
                 linear(p + "attn.out"), linear(p + "mlp.fc1"), linear(p + "mlp.fc2")};
  };
  w->query_proj = linear("query_proj");
  w->ref_proj = linear("ref_proj");
  w->state_proj = linear("state_proj");
  for (int i = 0; i < a.ref_layers; ++i)
    w->ref_blocks.push_back(block(absl::StrCat("ref_blocks.", i, ".")));
  for (int i = 0; i < a.temp_layers; ++i) {
    w->temp_blocks.push_back(block(absl::StrCat("temp_blocks.", i, ".")));
  }
  w->ref_norm = norm("ref_norm");
  w->temp_norm = norm("temp_norm");
  const NamedTensor& fuse = *by_name.at("fuse.weight");  // [d, 2d]
  w->fuse_e = PackLinear(fuse.data.data(), 2 * a.hidden, by_name.at("fuse.bias")->data.data(),
                         a.hidden, a.hidden);
  w->fuse_z = PackLinear(fuse.data.data() + a.hidden, 2 * a.hidden, nullptr, a.hidden, a.hidden);
  w->decoder = linear("decoder");

  w->heads = a.heads;
  w->head_dim = a.hidden / a.heads;
  w->ln_eps = float(a.ln_eps);
  const int max_pos = std::max(a.max_refs, a.window - 1);
  const int half = w->head_dim / 2;
  w->rope_cos.resize(max_pos + 1, half);
  w->rope_sin.resize(max_pos + 1, half);
  for (int p = 0; p <= max_pos; ++p) {
    for (int i = 0; i < half; ++i) {
      const double theta = RopeAngle(p, i, w->head_dim, a.rope_base);
      w->rope_cos(p, i) = float(std::cos(theta));
      w->rope_sin(p, i) = float(std::sin(theta));
    }
  }
  return std::unique_ptr<Engine>(new Engine(meta, std::move(w)));
}

absl::StatusOr<std::unique_ptr<Engine>> Engine::Load(const std::string& model_dir,
                                                     const std::string& expected_encoder_id) {
  VICX_ASSIGN_OR_RETURN(ModelMeta meta, ReadModelJson(JoinPath(model_dir, kModelJson)));
  if (!expected_encoder_id.empty() && expected_encoder_id != meta.encoder_id) {
    return absl::FailedPreconditionError(absl::StrCat(
        "model '", model_dir, "' was trained on features of encoder '", meta.encoder_id,
        "' but the caller's features come from encoder '", expected_encoder_id, "'"));
  }
  const std::string path = JoinPath(model_dir, meta.weights_file);
  VICX_ASSIGN_OR_RETURN(const std::string bytes, ReadFile(path));
  if (bytes.size() != meta.weights_size) {
    return absl::DataLossError(absl::StrCat("weights '", path, "' are ", bytes.size(),
                                            " bytes but model.json records ", meta.weights_size,
                                            " (truncated or replaced?)"));
  }
  const std::string sha = Sha256Hex(bytes);
  if (sha != meta.weights_sha256) {
    return absl::DataLossError(absl::StrCat("weights '", path, "' have sha256 ", sha,
                                            " but model.json records ", meta.weights_sha256));
  }
  VICX_ASSIGN_OR_RETURN(const std::vector<NamedTensor> tensors, DecodeSafetensors(bytes, path));
  absl::StatusOr<std::unique_ptr<Engine>> engine = FromTensors(meta, tensors);
  if (!engine.ok()) {
    return absl::Status(engine.status().code(),
                        absl::StrCat("weights '", path, "': ", engine.status().message()));
  }
  const Architecture& a = meta.arch;
  spdlog::info(
      "v2t: loaded '{}': d={} heads={} layers={}+{} rounds={} window={} refs={} "
      "image_dim={} kernels {} encoder {}",
      model_dir, a.hidden, a.heads, a.ref_layers, a.temp_layers, a.rounds, a.window, a.max_refs,
      a.image_dim, ActiveKernelSet(), meta.encoder_id);
  return engine;
}

// ---------------------------------------------------------------------------------------------
// Forward

absl::Status Engine::Forward(const std::vector<Window>& batch,
                             std::vector<std::vector<float>>* out) const {
  if (out == nullptr) return absl::InvalidArgumentError("Forward: 'out' is null");
  const Architecture& a = meta_.arch;
  for (size_t i = 0; i < batch.size(); ++i) VICX_RETURN_IF_ERROR(ValidateWindow(a, batch[i], i));
  out->assign(batch.size(), {});
  if (batch.empty()) return absl::OkStatus();
  const Weights& w = *w_;
  const size_t dim = size_t(a.image_dim);

  // Stack every frame of every window (queries) and every valid reference (the rest are
  // ignored by the mask, so they are never computed and may hold anything).
  std::vector<Group> windows, frame_refs;
  std::vector<int> time_pos, ref_pos;
  int num_frames = 0, num_refs = 0;
  for (const Window& win : batch) {
    windows.push_back({num_frames, win.frames});
    num_frames += win.frames;
    for (int t = 0; t < win.frames; ++t) {
      time_pos.push_back(t);
      frame_refs.push_back({num_refs, win.num_valid[size_t(t)]});
      for (int j = 0; j < win.num_valid[size_t(t)]; ++j) ref_pos.push_back(j + 1);
      num_refs += win.num_valid[size_t(t)];
    }
  }
  Mat query_img(num_frames, a.image_dim), ref_img(num_refs, a.image_dim),
      ref_state(num_refs, kStateDim);
  {
    int f = 0, r = 0;
    for (const Window& win : batch) {
      for (int t = 0; t < win.frames; ++t, ++f) {
        std::copy_n(win.query.data() + size_t(t) * dim, dim, query_img.row(f).data());
        for (int j = 0; j < win.num_valid[size_t(t)]; ++j, ++r) {
          const size_t slot = size_t(t) * size_t(win.slots) + size_t(j);
          std::copy_n(win.ref_image.data() + slot * dim, dim, ref_img.row(r).data());
          std::copy_n(win.ref_state.data() + slot * kStateDim, kStateDim, ref_state.row(r).data());
        }
      }
    }
  }

  // e_r = ref_proj(u) + state_proj(s); the reference stream never depends on the round.
  RefCache refs;
  if (num_refs > 0) {
    Mat e_r = Apply(w.ref_proj, ref_img);
    ApplyAdd(w.state_proj, ref_state, &e_r);
    refs = RunReferenceStream(w, std::move(e_r), ref_pos, frame_refs);
  } else {
    refs.k.assign(w.ref_blocks.size(), Mat(0, a.hidden));
    refs.v.assign(w.ref_blocks.size(), Mat(0, a.hidden));
  }

  const Mat e_q = Apply(w.query_proj, query_img);
  const Mat fuse_eq = Apply(w.fuse_e, e_q);  // fuse's e_q half and bias, the same every round

  Mat q = e_q, z;
  for (int k = 0; k < a.rounds; ++k) {
    Mat x = q;
    for (size_t l = 0; l < w.ref_blocks.size(); ++l) {
      QueryRefBlock(w, w.ref_blocks[l], refs.k[l], refs.v[l], frame_refs, &x);
    }
    Mat y = LayerNorm(w.ref_norm, x, w.ln_eps);  // h_t
    for (const Block& b : w.temp_blocks) TemporalBlock(w, b, time_pos, windows, &y);
    z = LayerNorm(w.temp_norm, y, w.ln_eps);
    if (k + 1 < a.rounds) {
      q = fuse_eq;
      ApplyAdd(w.fuse_z, z, &q);
    }
  }
  Mat states = Apply(w.decoder, z);
  if (a.decoder_anchor == DecoderAnchor::kRefMean) {
    for (int f = 0; f < num_frames; ++f) {
      const Group& g = frame_refs[size_t(f)];
      if (g.count > 0) {
        states.row(f) += ref_state.middleRows(g.begin, g.count).colwise().mean();
      }
    }
  }

  for (size_t i = 0; i < batch.size(); ++i) {
    const Group& g = windows[i];
    const float* src = states.row(g.begin).data();
    (*out)[i].assign(src, src + size_t(g.count) * kStateDim);
  }
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------------------------
// Long videos

std::vector<std::pair<int, int>> WindowSpans(int num_frames, int window, int overlap) {
  std::vector<std::pair<int, int>> spans;
  if (num_frames < 1 || window < 1) return spans;
  if (num_frames <= window) return {{0, num_frames}};
  const int stride = window - std::clamp(overlap, 0, window - 1);
  for (int s = 0; s + window < num_frames; s += stride) spans.push_back({s, window});
  spans.push_back({num_frames - window, window});
  return spans;
}

std::vector<float> BlendWindows(int num_frames, const std::vector<std::pair<int, int>>& spans,
                                const std::vector<std::vector<float>>& outputs) {
  const size_t n = size_t(std::max(num_frames, 0));
  std::vector<float> out(n * kStateDim, 0.0f);
  std::vector<double> acc(n * kStateDim, 0.0), wsum(n, 0.0);
  for (size_t i = 0; i < spans.size() && i < outputs.size(); ++i) {
    const auto [start, len] = spans[i];
    const int end = start + len;
    // Overlap with the neighbours: the weight ramps up across the first, down across the last,
    // so that in a two-window overlap of m frames the weights are k/(m+1) and 1 - k/(m+1).
    const int left = i > 0 ? std::max(0, spans[i - 1].first + spans[i - 1].second - start) : 0;
    const int right = i + 1 < spans.size() ? std::max(0, end - spans[i + 1].first) : 0;
    const int have = int(std::min<size_t>(size_t(std::max(len, 0)), outputs[i].size() / kStateDim));
    for (int k = 0; k < have; ++k) {
      const int f = start + k;
      if (f < 0 || f >= num_frames) continue;
      double wl = 1, wr = 1;
      if (k < left) wl = double(k + 1) / double(left + 1);
      if (len - 1 - k < right) wr = double(len - k) / double(right + 1);
      const double wt = std::min(wl, wr);
      wsum[size_t(f)] += wt;
      for (int c = 0; c < kStateDim; ++c) {
        acc[size_t(f) * kStateDim + c] += wt * outputs[i][size_t(k) * kStateDim + c];
      }
    }
  }
  // Normalising makes the weights sum to 1 even where three windows meet (a short last
  // stride), and is exact already for the two-window ramps above.
  for (size_t f = 0; f < n; ++f) {
    if (wsum[f] <= 0) continue;
    for (int c = 0; c < kStateDim; ++c)
      out[f * kStateDim + c] = float(acc[f * kStateDim + c] / wsum[f]);
  }
  return out;
}

void RopeRotate(float* v, int head_dim, int pos, double rope_base) {
  const int half = head_dim / 2;
  for (int i = 0; i < half; ++i) {
    const double theta = RopeAngle(pos, i, head_dim, rope_base);
    const float c = float(std::cos(theta)), s = float(std::sin(theta));
    const float a = v[i], b = v[i + half];
    v[i] = a * c - b * s;
    v[i + half] = a * s + b * c;
  }
}

}  // namespace vicx::v2t
