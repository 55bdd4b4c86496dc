// Hand-written optimizers for V2T-ICON training: Muon for the hidden matrices, AdamW for the
// rest (the paper's recipe), plus global gradient-norm clipping.
//
// LibTorch 1.13 has no Muon, and having both optimizers here keeps their state in one format
// that the trainer checkpoints and restores exactly. All updates run under NoGradGuard on the
// parameters in place; a parameter whose gradient is undefined (unused this step, e.g. `fuse`
// with one round) is left untouched and its state does not advance.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "absl/status/status.h"

namespace vicx::train {

struct NamedParam {
  std::string name;
  torch::Tensor param;
};

// The Newton-Schulz quintic iteration that maps a matrix to (approximately) the orthogonal
// factor of its polar decomposition: singular values pushed towards 1, singular vectors kept.
// Coefficients (3.4445, -4.7750, 2.0315), after scaling to unit Frobenius norm.
torch::Tensor NewtonSchulz(const torch::Tensor& g, int steps = 5);

struct MuonOptions {
  double momentum = 0.95;
  int ns_steps = 5;
  double weight_decay = 0.01;
};

// Muon: momentum b = mu b + g, Nesterov u = g + mu b, O = NewtonSchulz(u), then
// W *= 1 - lr wd (decoupled decay) and W -= lr * 0.2 sqrt(max(rows, cols)) O, the scale that
// gives orthogonalised updates the RMS of an AdamW update so one lr serves both optimizers.
class Muon {
 public:
  Muon(std::vector<NamedParam> params, const MuonOptions& options);
  void Step(double lr);
  void Save(torch::serialize::OutputArchive* archive, const std::string& prefix) const;
  absl::Status Load(torch::serialize::InputArchive* archive, const std::string& prefix);
  const std::vector<NamedParam>& params() const { return params_; }

 private:
  std::vector<NamedParam> params_;
  std::vector<torch::Tensor> momentum_;
  MuonOptions o_;
};

struct AdamWOptions {
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  double weight_decay = 0.01;
};

// AdamW as torch.optim.AdamW computes it (bias-corrected moments, decoupled decay applied
// before the update).
class AdamW {
 public:
  AdamW(std::vector<NamedParam> params, const AdamWOptions& options);
  void Step(double lr);
  void Save(torch::serialize::OutputArchive* archive, const std::string& prefix) const;
  absl::Status Load(torch::serialize::InputArchive* archive, const std::string& prefix);
  const std::vector<NamedParam>& params() const { return params_; }

 private:
  std::vector<NamedParam> params_;
  std::vector<torch::Tensor> exp_avg_, exp_avg_sq_;
  std::vector<int64_t> steps_;
  AdamWOptions o_;
};

// Scales all gradients so that their global L2 norm is at most `max_norm`; returns the norm
// before clipping.
double ClipGradNorm(const std::vector<torch::Tensor>& params, double max_norm);

}  // namespace vicx::train
