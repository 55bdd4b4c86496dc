// V2T-ICON as a LibTorch module: the trainable twin of the Eigen engine in core/v2t/.
//
// docs/v2t-icon-model.md fixes the function; both implementations must agree to 1e-4 on the
// same weights, so parameter names are the doc's tensor names (the module tree mirrors them)
// and the forward pass follows the doc step by step. Because no reference token ever reads the
// query, the reference stream is the same in every round: forward() runs it once per window
// and lets each round's query token attend to the cached per-layer reference keys and values
// (as the engine does). ForwardFullSequence() is the doc taken literally - the full
// [query, refs] sequence with the additive mask, recomputed every round - and serves as the
// oracle that the fast path is checked against.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "core/base/safetensors.h"
#include "core/v2t/model.h"

namespace vicx::train {

// Cosine and sine tables of "rotate half" RoPE for integer positions: [P, head_dim / 2] each.
struct RopeTable {
  torch::Tensor cos, sin;
};
RopeTable MakeRope(const std::vector<int64_t>& positions, int head_dim, double base);
// x: [..., S, head_dim] rotated per position (the table's rows match the S axis).
torch::Tensor ApplyRope(const torch::Tensor& x, const RopeTable& rope);

// The doc's reference-attention mask for sequences [query, ref_1 .. ref_N]: [M, N+1, N+1],
// 0 where token i may attend to token m, -inf elsewhere. `num_valid`: [M] int64.
torch::Tensor RefAttentionMask(const torch::Tensor& num_valid, int n);

struct AttentionImpl : torch::nn::Module {
  AttentionImpl(int hidden, int heads);
  torch::nn::Linear qkv{nullptr}, out{nullptr};
};
TORCH_MODULE(Attention);

struct MlpImpl : torch::nn::Module {
  MlpImpl(int hidden, int mlp_ratio);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(Mlp);

// One pre-norm transformer block with RoPE.
struct BlockImpl : torch::nn::Module {
  BlockImpl(int hidden, int heads, int mlp_ratio, double ln_eps);

  // x: [M, S, d]; `rope` has S rows. `extra_k`/`extra_v` ([M, H, E, hd], already rotated) are
  // keys and values of E further tokens that x's tokens may read; `mask` ([M, S, S+E], the
  // sequence's own tokens first) is added to the scores, or undefined for no mask. The keys and
  // values of x's own tokens are returned through `k_out`/`v_out` when not null.
  torch::Tensor forward(const torch::Tensor& x, const RopeTable& rope, const torch::Tensor& extra_k,
                        const torch::Tensor& extra_v, const torch::Tensor& mask,
                        torch::Tensor* k_out = nullptr, torch::Tensor* v_out = nullptr);
  // Only the rotated keys and values of x (what later readers of x need), [M, H, S, hd] each.
  void KeysValues(const torch::Tensor& x, const RopeTable& rope, torch::Tensor* k,
                  torch::Tensor* v);

  int hidden, heads;
  torch::nn::LayerNorm ln1{nullptr}, ln2{nullptr};
  Attention attn{nullptr};
  Mlp mlp{nullptr};
};
TORCH_MODULE(Block);

class V2tIconImpl : public torch::nn::Module {
 public:
  explicit V2tIconImpl(const v2t::Architecture& arch);

  // query [B,T,D], ref_image [B,T,N,D], ref_state_norm [B,T,N,4], num_valid [B,T] int64 in
  // 0..N -> normalised states [B,T,4]. Slots j >= num_valid are ignored whatever they hold.
  // Any T >= 1 and N >= 0 work (the weights do not depend on them).
  torch::Tensor forward(const torch::Tensor& query, const torch::Tensor& ref_image,
                        const torch::Tensor& ref_state_norm, const torch::Tensor& num_valid);

  // The same function computed literally as the doc writes it. When `ref_stream` is not null,
  // it receives, per round, the reference tokens' outputs of the last reference block
  // ([B,T,N,d]) - the test hook showing that references never see the query.
  torch::Tensor ForwardFullSequence(const torch::Tensor& query, const torch::Tensor& ref_image,
                                    const torch::Tensor& ref_state_norm,
                                    const torch::Tensor& num_valid,
                                    std::vector<torch::Tensor>* ref_stream = nullptr);

  const v2t::Architecture& arch() const { return arch_; }

  // Every parameter under its doc name, as float32 row-major copies.
  std::vector<NamedTensor> ToNamedTensors() const;
  // Copies weights in; a missing, extra or mis-shaped tensor is an error naming it.
  absl::Status LoadNamedTensors(const std::vector<NamedTensor>& tensors);

  torch::nn::Linear query_proj{nullptr}, ref_proj{nullptr}, state_proj{nullptr};
  torch::nn::ModuleList ref_blocks{nullptr}, temp_blocks{nullptr};
  torch::nn::LayerNorm ref_norm{nullptr}, temp_norm{nullptr};
  torch::nn::Linear fuse{nullptr}, decoder{nullptr};

 private:
  struct Embedded {
    torch::Tensor eq;     // [M, 1, d]
    torch::Tensor er;     // [M, N, d]
    torch::Tensor valid;  // [M] int64
  };
  Embedded Embed(const torch::Tensor& query, const torch::Tensor& ref_image,
                 const torch::Tensor& ref_state_norm, const torch::Tensor& num_valid);
  // h [B, T, d] -> z [B, T, d] through the temporal blocks and temp_norm.
  torch::Tensor Temporal(const torch::Tensor& h);
  // z [B, T, d] -> states [B, T, 4]: the decoder, plus the references' mean state when the
  // architecture anchors on it (valid [M] as Embedded holds it).
  torch::Tensor Decode(const torch::Tensor& z, const torch::Tensor& ref_state_norm,
                       const torch::Tensor& valid);
  Block ref_block(size_t i);

  v2t::Architecture arch_;
};
TORCH_MODULE(V2tIcon);

// Whether a parameter (by doc name) is one of the hidden 2-D matrices that Muon updates.
bool IsMuonParameter(const std::string& name);

}  // namespace vicx::train
