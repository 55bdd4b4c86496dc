#include "client/model/train/model.h"

#include <cmath>
#include <limits>
#include <map>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace vicx::train {
namespace {

std::vector<int64_t> Range(int64_t from, int64_t to) {
  std::vector<int64_t> v;
  for (int64_t i = from; i < to; ++i) v.push_back(i);
  return v;
}

std::string ShapeText(const std::vector<int64_t>& s) {
  return absl::StrCat("[", absl::StrJoin(s, ", "), "]");
}

}  // namespace

RopeTable MakeRope(const std::vector<int64_t>& positions, int head_dim, double base) {
  const int half = head_dim / 2;
  // Angles in double, as the engine may compute them, so both sides round the same way.
  std::vector<float> c(positions.size() * size_t(half)), s(c.size());
  for (size_t p = 0; p < positions.size(); ++p) {
    for (int i = 0; i < half; ++i) {
      const double theta =
          double(positions[p]) * std::pow(base, -2.0 * double(i) / double(head_dim));
      c[p * size_t(half) + size_t(i)] = float(std::cos(theta));
      s[p * size_t(half) + size_t(i)] = float(std::sin(theta));
    }
  }
  const auto n = int64_t(positions.size());
  return {torch::tensor(c).reshape({n, half}), torch::tensor(s).reshape({n, half})};
}

torch::Tensor ApplyRope(const torch::Tensor& x, const RopeTable& rope) {
  const int64_t half = x.size(-1) / 2;
  const torch::Tensor x1 = x.narrow(-1, 0, half), x2 = x.narrow(-1, half, half);
  return torch::cat({x1 * rope.cos - x2 * rope.sin, x1 * rope.sin + x2 * rope.cos}, -1);
}

torch::Tensor RefAttentionMask(const torch::Tensor& num_valid, int n) {
  const torch::Tensor idx = torch::arange(n + 1, torch::kLong);
  const torch::Tensor m = idx.view({1, 1, n + 1});  // attended token
  const torch::Tensor i = idx.view({1, n + 1, 1});  // attending token
  const torch::Tensor nv = num_valid.reshape({-1, 1, 1}).to(torch::kLong);
  // Token i reads m iff m == i or m is a valid reference (for i a reference or the query
  // alike); column 0 (the query) is thus readable only by the query itself.
  const torch::Tensor allowed = (m == i) | ((m >= 1) & (m <= nv));
  return torch::zeros(allowed.sizes(), torch::kFloat)
      .masked_fill(allowed.logical_not(), -std::numeric_limits<float>::infinity());
}

AttentionImpl::AttentionImpl(int hidden, int heads) {
  (void)heads;
  qkv = register_module("qkv", torch::nn::Linear(hidden, 3 * hidden));
  out = register_module("out", torch::nn::Linear(hidden, hidden));
}

MlpImpl::MlpImpl(int hidden, int mlp_ratio) {
  fc1 = register_module("fc1", torch::nn::Linear(hidden, mlp_ratio * hidden));
  fc2 = register_module("fc2", torch::nn::Linear(mlp_ratio * hidden, hidden));
}

torch::Tensor MlpImpl::forward(const torch::Tensor& x) {
  return fc2(torch::gelu(fc1(x)));  // exact (erf) GELU, as the doc fixes
}

BlockImpl::BlockImpl(int hidden_, int heads_, int mlp_ratio, double ln_eps)
    : hidden(hidden_), heads(heads_) {
  ln1 = register_module("ln1",
                        torch::nn::LayerNorm(torch::nn::LayerNormOptions({hidden}).eps(ln_eps)));
  attn = register_module("attn", Attention(hidden, heads));
  ln2 = register_module("ln2",
                        torch::nn::LayerNorm(torch::nn::LayerNormOptions({hidden}).eps(ln_eps)));
  mlp = register_module("mlp", Mlp(hidden, mlp_ratio));
}

torch::Tensor BlockImpl::forward(const torch::Tensor& x, const RopeTable& rope,
                                 const torch::Tensor& extra_k, const torch::Tensor& extra_v,
                                 const torch::Tensor& mask, torch::Tensor* k_out,
                                 torch::Tensor* v_out) {
  const int64_t m = x.size(0), s = x.size(1), hd = hidden / heads;
  const torch::Tensor qkv = attn->qkv(ln1(x));
  // Columns: Q, K, V blocks of d, each split into heads of hd contiguous columns.
  const torch::Tensor parts = qkv.view({m, s, 3, heads, hd}).permute({2, 0, 3, 1, 4});
  const torch::Tensor q = ApplyRope(parts[0], rope);
  torch::Tensor k = ApplyRope(parts[1], rope);
  torch::Tensor v = parts[2];
  if (k_out) *k_out = k;
  if (v_out) *v_out = v;
  if (extra_k.defined()) {
    k = torch::cat({k, extra_k}, 2);
    v = torch::cat({v, extra_v}, 2);
  }
  torch::Tensor scores = torch::matmul(q, k.transpose(-2, -1)) / std::sqrt(double(hd));
  if (mask.defined()) scores = scores + mask.unsqueeze(1);
  const torch::Tensor o =
      torch::matmul(torch::softmax(scores, -1), v).permute({0, 2, 1, 3}).reshape({m, s, hidden});
  const torch::Tensor y = x + attn->out(o);
  return y + mlp(ln2(y));
}

void BlockImpl::KeysValues(const torch::Tensor& x, const RopeTable& rope, torch::Tensor* k,
                           torch::Tensor* v) {
  const int64_t m = x.size(0), s = x.size(1), hd = hidden / heads;
  // Only the K and V rows of W_qkv: the queries of these tokens are never needed.
  const torch::Tensor kv = torch::linear(ln1(x), attn->qkv->weight.narrow(0, hidden, 2 * hidden),
                                         attn->qkv->bias.narrow(0, hidden, 2 * hidden));
  const torch::Tensor parts = kv.view({m, s, 2, heads, hd}).permute({2, 0, 3, 1, 4});
  *k = ApplyRope(parts[0], rope);
  *v = parts[1];
}

V2tIconImpl::V2tIconImpl(const v2t::Architecture& a) : arch_(a) {
  const int d = a.hidden;
  query_proj = register_module("query_proj", torch::nn::Linear(a.image_dim, d));
  ref_proj = register_module("ref_proj", torch::nn::Linear(a.image_dim, d));
  state_proj = register_module("state_proj", torch::nn::Linear(a.state_dim, d));
  ref_blocks = register_module("ref_blocks", torch::nn::ModuleList());
  for (int i = 0; i < a.ref_layers; ++i)
    ref_blocks->push_back(Block(d, a.heads, a.mlp_ratio, a.ln_eps));
  temp_blocks = register_module("temp_blocks", torch::nn::ModuleList());
  for (int i = 0; i < a.temp_layers; ++i)
    temp_blocks->push_back(Block(d, a.heads, a.mlp_ratio, a.ln_eps));
  ref_norm = register_module("ref_norm",
                             torch::nn::LayerNorm(torch::nn::LayerNormOptions({d}).eps(a.ln_eps)));
  temp_norm = register_module("temp_norm",
                              torch::nn::LayerNorm(torch::nn::LayerNormOptions({d}).eps(a.ln_eps)));
  fuse = register_module("fuse", torch::nn::Linear(2 * d, d));
  decoder = register_module("decoder", torch::nn::Linear(d, a.state_dim));
}

Block V2tIconImpl::ref_block(size_t i) { return Block(ref_blocks->ptr<BlockImpl>(i)); }

V2tIconImpl::Embedded V2tIconImpl::Embed(const torch::Tensor& query, const torch::Tensor& ref_image,
                                         const torch::Tensor& ref_state_norm,
                                         const torch::Tensor& num_valid) {
  const int64_t b = query.size(0), t = query.size(1), dim = query.size(2);
  const int64_t n = ref_image.size(2), m = b * t;
  Embedded e;
  e.eq = query_proj->forward(query.reshape({m, dim})).unsqueeze(1);
  e.valid = num_valid.reshape({m}).to(torch::kLong).clamp(0, n);
  // Invalid slots are zeroed before use so that whatever they hold (NaN included) cannot leak
  // through 0 * x in the attention products.
  const torch::Tensor drop =
      (torch::arange(n, torch::kLong).unsqueeze(0) >= e.valid.unsqueeze(1)).unsqueeze(-1);
  const torch::Tensor ri = ref_image.reshape({m, n, dim}).masked_fill(drop, 0.0);
  const torch::Tensor rs = ref_state_norm.reshape({m, n, arch_.state_dim}).masked_fill(drop, 0.0);
  e.er = ref_proj->forward(ri) + state_proj->forward(rs);
  return e;
}

torch::Tensor V2tIconImpl::Temporal(const torch::Tensor& h) {
  const RopeTable rope = MakeRope(Range(0, h.size(1)), arch_.hidden / arch_.heads, arch_.rope_base);
  torch::Tensor z = h;
  for (size_t i = 0; i < temp_blocks->size(); ++i) {
    z = temp_blocks->ptr<BlockImpl>(i)->forward(z, rope, {}, {}, {});
  }
  return temp_norm(z);
}

torch::Tensor V2tIconImpl::forward(const torch::Tensor& query, const torch::Tensor& ref_image,
                                   const torch::Tensor& ref_state_norm,
                                   const torch::Tensor& num_valid) {
  const int64_t b = query.size(0), t = query.size(1), n = ref_image.size(2), m = b * t;
  const int hd = arch_.hidden / arch_.heads;
  const Embedded e = Embed(query, ref_image, ref_state_norm, num_valid);
  const torch::Tensor mask = RefAttentionMask(e.valid, int(n));
  const size_t layers = ref_blocks->size();

  // The reference stream, once: its tokens never read the query, so it is the same in every
  // round. Only the keys and values of each layer's input are needed by the query, so the last
  // layer computes nothing else.
  std::vector<torch::Tensor> ks(layers), vs(layers);
  if (n > 0) {
    const RopeTable rope = MakeRope(Range(1, n + 1), hd, arch_.rope_base);
    const torch::Tensor mask_rr = mask.slice(1, 1).slice(2, 1);
    torch::Tensor r = e.er;
    for (size_t l = 0; l < layers; ++l) {
      if (l + 1 < layers) {
        r = ref_block(l)->forward(r, rope, {}, {}, mask_rr, &ks[l], &vs[l]);
      } else {
        ref_block(l)->KeysValues(r, rope, &ks[l], &vs[l]);
      }
    }
  }
  const RopeTable rope_q = MakeRope({0}, hd, arch_.rope_base);
  const torch::Tensor mask_q = mask.slice(1, 0, 1);  // [M, 1, 1 + N]

  torch::Tensor q = e.eq, z;
  for (int k = 0; k < arch_.rounds; ++k) {
    torch::Tensor x = q;
    for (size_t l = 0; l < layers; ++l) x = ref_block(l)->forward(x, rope_q, ks[l], vs[l], mask_q);
    z = Temporal(ref_norm(x).reshape({b, t, arch_.hidden}));
    if (k + 1 < arch_.rounds) q = fuse(torch::cat({e.eq, z.reshape({m, 1, arch_.hidden})}, -1));
  }
  return Decode(z, ref_state_norm, e.valid);
}

torch::Tensor V2tIconImpl::ForwardFullSequence(const torch::Tensor& query,
                                               const torch::Tensor& ref_image,
                                               const torch::Tensor& ref_state_norm,
                                               const torch::Tensor& num_valid,
                                               std::vector<torch::Tensor>* ref_stream) {
  const int64_t b = query.size(0), t = query.size(1), n = ref_image.size(2), m = b * t;
  const Embedded e = Embed(query, ref_image, ref_state_norm, num_valid);
  const torch::Tensor mask = RefAttentionMask(e.valid, int(n));
  const RopeTable rope = MakeRope(Range(0, n + 1), arch_.hidden / arch_.heads, arch_.rope_base);
  torch::Tensor q = e.eq, z;
  for (int k = 0; k < arch_.rounds; ++k) {
    torch::Tensor x = torch::cat({q, e.er}, 1);
    for (size_t l = 0; l < ref_blocks->size(); ++l)
      x = ref_block(l)->forward(x, rope, {}, {}, mask);
    if (ref_stream) ref_stream->push_back(x.slice(1, 1).reshape({b, t, n, arch_.hidden}));
    z = Temporal(ref_norm(x.select(1, 0)).reshape({b, t, arch_.hidden}));
    if (k + 1 < arch_.rounds) q = fuse(torch::cat({e.eq, z.reshape({m, 1, arch_.hidden})}, -1));
  }
  return Decode(z, ref_state_norm, e.valid);
}

torch::Tensor V2tIconImpl::Decode(const torch::Tensor& z, const torch::Tensor& ref_state_norm,
                                  const torch::Tensor& valid) {
  torch::Tensor out = decoder(z);  // [B, T, 4]
  if (arch_.decoder_anchor != v2t::DecoderAnchor::kRefMean || ref_state_norm.size(2) == 0) {
    return out;
  }
  const int64_t b = z.size(0), t = z.size(1), n = ref_state_norm.size(2);
  // Mean of the valid slots (0 where a frame has none); invalid slots may hold anything.
  const torch::Tensor keep =
      (torch::arange(n, torch::kLong).unsqueeze(0) < valid.unsqueeze(1)).unsqueeze(-1);  // [M,N,1]
  const torch::Tensor rs =
      ref_state_norm.reshape({b * t, n, arch_.state_dim}).masked_fill(keep.logical_not(), 0.0);
  const torch::Tensor count = valid.clamp_min(1).to(rs.scalar_type()).unsqueeze(-1);  // [M,1]
  return out + (rs.sum(1) / count).reshape({b, t, arch_.state_dim});
}

std::vector<NamedTensor> V2tIconImpl::ToNamedTensors() const {
  std::vector<NamedTensor> out;
  for (const auto& item : named_parameters(/*recurse=*/true)) {
    const torch::Tensor t = item.value().detach().to(torch::kFloat).contiguous();
    NamedTensor nt;
    nt.name = item.key();
    nt.shape = t.sizes().vec();
    nt.data.assign(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
    out.push_back(std::move(nt));
  }
  return out;
}

absl::Status V2tIconImpl::LoadNamedTensors(const std::vector<NamedTensor>& tensors) {
  std::map<std::string, const NamedTensor*> by_name;
  for (const NamedTensor& t : tensors) {
    if (!by_name.emplace(t.name, &t).second)
      return absl::InvalidArgumentError(absl::StrCat("tensor '", t.name, "' given twice"));
  }
  auto params = named_parameters(/*recurse=*/true);
  for (const auto& item : params) {
    auto it = by_name.find(item.key());
    if (it == by_name.end())
      return absl::NotFoundError(absl::StrCat("tensor '", item.key(), "' is missing"));
    const std::vector<int64_t> want = item.value().sizes().vec();
    if (it->second->shape != want) {
      return absl::InvalidArgumentError(absl::StrCat("tensor '", item.key(), "' has shape ",
                                                     ShapeText(it->second->shape), ", expected ",
                                                     ShapeText(want)));
    }
    if (int64_t(it->second->data.size()) != item.value().numel()) {
      return absl::InvalidArgumentError(
          absl::StrCat("tensor '", item.key(), "' holds the wrong number of values"));
    }
  }
  if (by_name.size() != params.size()) {
    for (const auto& [name, t] : by_name) {
      if (!params.contains(name))
        return absl::InvalidArgumentError(absl::StrCat("unexpected tensor '", name, "'"));
    }
  }
  torch::NoGradGuard no_grad;
  for (auto& item : params) {
    const NamedTensor& t = *by_name.at(item.key());
    item.value().copy_(torch::from_blob(const_cast<float*>(t.data.data()), t.shape, torch::kFloat));
  }
  return absl::OkStatus();
}

bool IsMuonParameter(const std::string& name) {
  if (name == "fuse.weight") return true;
  if (!absl::StartsWith(name, "ref_blocks.") && !absl::StartsWith(name, "temp_blocks."))
    return false;
  for (const char* suffix :
       {".attn.qkv.weight", ".attn.out.weight", ".mlp.fc1.weight", ".mlp.fc2.weight"}) {
    if (absl::EndsWith(name, suffix)) return true;
  }
  return false;
}

}  // namespace vicx::train
