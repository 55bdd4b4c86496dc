#include "client/model/train/optim.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace vicx::train {
namespace {

absl::Status ReadState(torch::serialize::InputArchive* archive, const std::string& key,
                       const torch::Tensor& like, torch::Tensor* out) {
  torch::Tensor t;
  if (!archive->try_read(key, t)) {
    return absl::NotFoundError(absl::StrCat("checkpoint lacks optimizer state '", key, "'"));
  }
  if (t.sizes() != like.sizes()) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint optimizer state '", key, "' has the wrong shape"));
  }
  *out = t.to(like.options()).clone();
  return absl::OkStatus();
}

}  // namespace

torch::Tensor NewtonSchulz(const torch::Tensor& g, int steps) {
  constexpr double a = 3.4445, b = -4.7750, c = 2.0315;
  torch::NoGradGuard no_grad;
  torch::Tensor x = g.to(torch::kFloat) / (g.norm().item<double>() + 1e-7);
  // Iterate on the wide orientation so that X X^T is the smaller Gram matrix.
  const bool tall = x.size(0) > x.size(1);
  if (tall) x = x.t();
  for (int i = 0; i < steps; ++i) {
    const torch::Tensor gram = torch::matmul(x, x.t());
    const torch::Tensor poly = b * gram + c * torch::matmul(gram, gram);
    x = a * x + torch::matmul(poly, x);
  }
  return tall ? x.t().contiguous() : x;
}

Muon::Muon(std::vector<NamedParam> params, const MuonOptions& options)
    : params_(std::move(params)), o_(options) {
  for (const NamedParam& p : params_) momentum_.push_back(torch::zeros_like(p.param));
}

void Muon::Step(double lr) {
  torch::NoGradGuard no_grad;
  for (size_t i = 0; i < params_.size(); ++i) {
    torch::Tensor& w = params_[i].param;
    const torch::Tensor& g = w.grad();
    if (!g.defined()) continue;
    momentum_[i].mul_(o_.momentum).add_(g);
    const torch::Tensor u = g + o_.momentum * momentum_[i];
    const torch::Tensor o = NewtonSchulz(u, o_.ns_steps);
    const double scale = 0.2 * std::sqrt(double(std::max(w.size(0), w.size(1))));
    w.mul_(1.0 - lr * o_.weight_decay);
    w.add_(o, -lr * scale);
  }
}

void Muon::Save(torch::serialize::OutputArchive* archive, const std::string& prefix) const {
  for (size_t i = 0; i < params_.size(); ++i)
    archive->write(absl::StrCat(prefix, params_[i].name, ".momentum"), momentum_[i], true);
}

absl::Status Muon::Load(torch::serialize::InputArchive* archive, const std::string& prefix) {
  for (size_t i = 0; i < params_.size(); ++i) {
    absl::Status st = ReadState(archive, absl::StrCat(prefix, params_[i].name, ".momentum"),
                                params_[i].param, &momentum_[i]);
    if (!st.ok()) return st;
  }
  return absl::OkStatus();
}

AdamW::AdamW(std::vector<NamedParam> params, const AdamWOptions& options)
    : params_(std::move(params)), o_(options) {
  for (const NamedParam& p : params_) {
    exp_avg_.push_back(torch::zeros_like(p.param));
    exp_avg_sq_.push_back(torch::zeros_like(p.param));
    steps_.push_back(0);
  }
}

void AdamW::Step(double lr) {
  torch::NoGradGuard no_grad;
  for (size_t i = 0; i < params_.size(); ++i) {
    torch::Tensor& w = params_[i].param;
    const torch::Tensor& g = w.grad();
    if (!g.defined()) continue;
    const int64_t t = ++steps_[i];
    exp_avg_[i].mul_(o_.beta1).add_(g, 1.0 - o_.beta1);
    exp_avg_sq_[i].mul_(o_.beta2).addcmul_(g, g, 1.0 - o_.beta2);
    const double bc1 = 1.0 - std::pow(o_.beta1, double(t));
    const double bc2 = 1.0 - std::pow(o_.beta2, double(t));
    const torch::Tensor denom = (exp_avg_sq_[i].sqrt() / std::sqrt(bc2)).add_(o_.eps);
    w.mul_(1.0 - lr * o_.weight_decay);
    w.addcdiv_(exp_avg_[i], denom, -lr / bc1);
  }
}

void AdamW::Save(torch::serialize::OutputArchive* archive, const std::string& prefix) const {
  for (size_t i = 0; i < params_.size(); ++i) {
    const std::string key = absl::StrCat(prefix, params_[i].name);
    archive->write(key + ".exp_avg", exp_avg_[i], true);
    archive->write(key + ".exp_avg_sq", exp_avg_sq_[i], true);
    archive->write(key + ".step", torch::tensor(steps_[i], torch::kLong), true);
  }
}

absl::Status AdamW::Load(torch::serialize::InputArchive* archive, const std::string& prefix) {
  for (size_t i = 0; i < params_.size(); ++i) {
    const std::string key = absl::StrCat(prefix, params_[i].name);
    absl::Status st = ReadState(archive, key + ".exp_avg", params_[i].param, &exp_avg_[i]);
    if (st.ok()) st = ReadState(archive, key + ".exp_avg_sq", params_[i].param, &exp_avg_sq_[i]);
    if (!st.ok()) return st;
    torch::Tensor step;
    if (!archive->try_read(key + ".step", step) || step.numel() != 1) {
      return absl::NotFoundError(absl::StrCat("checkpoint lacks optimizer state '", key, ".step'"));
    }
    steps_[i] = step.item<int64_t>();
  }
  return absl::OkStatus();
}

double ClipGradNorm(const std::vector<torch::Tensor>& params, double max_norm) {
  torch::NoGradGuard no_grad;
  double sq = 0;
  for (const torch::Tensor& p : params) {
    if (p.grad().defined()) sq += p.grad().to(torch::kDouble).square().sum().item<double>();
  }
  const double norm = std::sqrt(sq);
  if (norm > max_norm) {
    const double coef = max_norm / (norm + 1e-6);
    for (const torch::Tensor& p : params) {
      if (p.grad().defined()) p.grad().mul_(coef);
    }
  }
  return norm;
}

}  // namespace vicx::train
