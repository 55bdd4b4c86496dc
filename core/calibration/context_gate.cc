#include "core/calibration/context_gate.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace vicx::calib {

absl::Status ValidateContextGate(const ContextGate& g) {
  if (!g.enabled) return absl::OkStatus();
  if (!std::isfinite(g.zero_similarity) || !std::isfinite(g.full_similarity) ||
      !(g.zero_similarity >= -1.0) || !(g.full_similarity <= 1.0) ||
      !(g.zero_similarity < g.full_similarity)) {
    return absl::InvalidArgumentError(
        absl::StrCat("context_gate: zero_similarity ", g.zero_similarity, ", full_similarity ",
                     g.full_similarity, " (need -1 <= zero_similarity < full_similarity <= 1)"));
  }
  if (g.rerank_candidates < 0 || g.rerank_candidates > kMaxRerankCandidates) {
    return absl::InvalidArgumentError(absl::StrCat("context_gate: rerank_candidates ",
                                                   g.rerank_candidates, " is outside 0..",
                                                   kMaxRerankCandidates));
  }
  if (!(g.rerank_spill_weight >= 0 && g.rerank_spill_weight <= kMaxRerankSpillWeight)) {
    return absl::InvalidArgumentError(absl::StrCat("context_gate: rerank_spill_weight ",
                                                   g.rerank_spill_weight, " is outside 0..",
                                                   kMaxRerankSpillWeight));
  }
  if (g.rerank_mask_grow < 0 || g.rerank_mask_grow > kMaxRerankMaskGrow) {
    return absl::InvalidArgumentError(absl::StrCat("context_gate: rerank_mask_grow ",
                                                   g.rerank_mask_grow, " is outside 0..",
                                                   kMaxRerankMaskGrow));
  }
  const bool distances_off = g.full_distance_m == 0 && g.zero_distance_m == 0;
  if (!distances_off && !(g.full_distance_m >= 0 && g.full_distance_m < g.zero_distance_m &&
                          g.zero_distance_m <= kMaxAgreementDistanceM)) {
    return absl::InvalidArgumentError(
        absl::StrCat("context_gate: full_distance_m ", g.full_distance_m, ", zero_distance_m ",
                     g.zero_distance_m, " (need 0 <= full_distance_m < zero_distance_m <= ",
                     kMaxAgreementDistanceM, ", or both 0)"));
  }
  return absl::OkStatus();
}

absl::Status ValidateSpillLayout(const ContextGate& g, const v2t::ImageLayout& l) {
  if (!g.enabled || g.rerank_spill_weight == 0 || l.patch_dim == 4) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat("context_gate: rerank_spill_weight needs patch_dim 4 (2 x 2 coverage "
                   "sub-cells per patch); the image layout has ",
                   l.patch_dim));
}

double ContextGateWeight(const ContextGate& g, double similarity, double distance_m) {
  if (!g.enabled) return 1.0;
  double w = (similarity - g.zero_similarity) / (g.full_similarity - g.zero_similarity);
  if (ChecksAgreement(g)) {
    w = std::min(w, (g.zero_distance_m - distance_m) / (g.zero_distance_m - g.full_distance_m));
  }
  return std::clamp(w, 0.0, 1.0);
}

bool ChecksAgreement(const ContextGate& g) { return g.enabled && g.zero_distance_m > 0; }

double MeanSimilarity(absl::Span<const Hit> refs) {
  double s = 0;
  for (const Hit& h : refs) s += double(h.score);
  return refs.empty() ? 0.0 : s / double(refs.size());
}

}  // namespace vicx::calib
