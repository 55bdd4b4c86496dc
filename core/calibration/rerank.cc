#include "core/calibration/rerank.h"

#include <algorithm>
#include <utility>

#include <Eigen/Core>

#include "core/encoders/arm_mask.h"

namespace vicx::calib {
namespace {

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

}  // namespace

bool ReRanksOnMasks(const ContextGate& g) {
  return g.enabled && g.rerank_candidates > 0 && g.rerank_mask_grow > 0;
}

double CoverageOverlap(absl::Span<const float> a, absl::Span<const float> b) {
  return CoverageScorer(a, 0, 0).Overlap(b);
}

double CoverageSpill(absl::Span<const float> query, absl::Span<const float> ref, int grid_h,
                     int grid_w) {
  return CoverageScorer(query, grid_h, grid_w).Spill(ref);
}

std::vector<Hit> ReRank(const ContextGate& gate, const v2t::ImageLayout& layout,
                        const ReferenceStore& store, const ImageFeatures& frame,
                        absl::Span<const Hit> candidates, int k) {
  const bool spill = gate.rerank_spill_weight > 0;
  std::vector<std::pair<double, Hit>> ranked;
  ranked.reserve(candidates.size());
  // Each candidate's overlap less the weighted spill, on what `read` gives of it.
  auto score_all = [&](auto& scorer, auto read) {
    for (const Hit& h : candidates) {
      const auto r = read(h);
      double score = scorer.Overlap(r);
      if (spill) score -= gate.rerank_spill_weight * scorer.Spill(r);
      ranked.push_back({score, h});
    }
  };
  // Frames without a mask on the store's grid (features encoded elsewhere) use the patch grids.
  const ArmMask& m = frame.arm_mask;
  if (ReRanksOnMasks(gate) && store.mask_width() > 0 && m.width == store.mask_width() &&
      m.height == store.mask_height() && m.bits.size() == ArmMaskWords(m.width, m.height)) {
    ArmMaskScorer scorer(m, gate.rerank_mask_grow);
    score_all(scorer, [&](const Hit& h) { return store.mask(h); });
  } else {
    std::vector<float> ref(static_cast<size_t>(store.patch_dim()));
    CoverageScorer scorer(frame.patches, spill ? layout.grid_h : 0, spill ? layout.grid_w : 0);
    score_all(scorer, [&](const Hit& h) {
      store.patches(h, ref.data());
      return absl::Span<const float>(ref);
    });
  }
  // Stable: equal scores keep their cosine order.
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<Hit> out;
  for (int j = 0; j < k && j < int(ranked.size()); ++j) out.push_back(ranked[size_t(j)].second);
  return out;
}

}  // namespace vicx::calib
