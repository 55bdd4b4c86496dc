// The context gate: how far V2T-ICON's output is trusted over its references, per frame, and
// which references the frames it does not trust get (the re-ranking, core/calibration/rerank.h).
// Set after training by `vicx calibrate-gate` and kept in the model's calibration.json.
#pragma once

#include <string>

#include "absl/status/status.h"
#include "absl/types/span.h"
#include "core/data/store.h"
#include "core/v2t/model.h"

namespace vicx::calib {

// How far the network's output is trusted over its references' mean state, by how similar a
// frame's references are to it (calibration.json "context_gate", optional; absent: always trusted).
// The network learned its corrections on the training embodiment, where every query has close
// references; a frame whose references are far less similar than that is outside what it
// learned (another arm, another camera), and there its corrections are extrapolation. The gate
// blends the two per frame: state = kNN + w (network - kNN), with w rising linearly from 0 at
// `zero_similarity` to 1 at `full_similarity` of the frame's mean reference similarity (cosine).
// `vicx calibrate-gate` sets both from percentiles of a training-embodiment validation set.
//
// The frames the gate hands wholly to their references (mean similarity at or below
// `zero_similarity`) also get other references when `rerank_candidates` > 0: of that many nearest
// by cosine, the ones whose patch grids (coverages) overlap the frame's best, by the overlap
// coefficient |A n B| / min(|A|, |B|). When two arms are in the same pose, the thinner
// silhouette lies inside the thicker one; cosine ranks by shared coverage instead, and on a
// thicker arm it prefers red-arm references nearer the camera, which look bigger (a median
// 33 mm too near on the industrial arm). Frames the network's output reaches at all keep
// their nearest references, so what the network reads and how it is weighted do not change.
//
// `rerank_spill_weight` > 0 subtracts that many times the frame's spill from the overlap: the
// share of the frame's coverage lying outside the reference's coverage grown by one cell. A
// reference in the same pose as a thicker arm lies inside it and is within a cell of all of it;
// one farther from the camera (smaller) also lies inside it, which the overlap alone cannot
// tell, but the frame's arm reaches beyond it. The spill reads the patch grid as the silhouette
// encoder lays it out (2 x 2 coverage sub-cells per patch), so it needs patch_dim 4.
//
// `rerank_mask_grow` > 0 scores overlap and spill on arm masks instead (core/encoders/arm_mask.h),
// for stores that keep them and frames translated from images: a pixel a cell at 224 px against the
// patch grid's 7, the reference grown by this many cells for the spill. A farther reference is a
// few pixels smaller, less than a patch cell, so the patch grid often cannot tell it from the same
// pose. Stores or frames without masks fall back to the patch grids.
//
// `zero_distance_m` > 0 also checks the network against its own references: w falls linearly
// from 1 where the network's xyz lies `full_distance_m` from its references' mean xyz to 0 at
// `zero_distance_m`, and the smaller of the two weights is used. Similar references do not
// mean the network can use them: references of an arm it never learned can look alike to each
// other and to the frame (the encoder sees a silhouette), and the network, which learned its
// corrections on red-arm references, then moves decimetres away from all of them. On the
// training embodiment it stays within centimetres of its references, so `vicx calibrate-gate`
// sets both distances from percentiles of that distance on the same validation set. The
// frames this hands to their references keep their nearest ones (no re-ranking): they are
// similar, only the network is not to be trusted with them.
struct ContextGate {
  bool enabled = false;
  double zero_similarity = 0;      // at or below: the references' mean state
  double full_similarity = 1;      // at or above: the network's output
  std::string calibration;         // how the two were chosen, for people (free text)
  int rerank_candidates = 0;       // 0: no re-ranking
  double rerank_spill_weight = 0;  // 0: the overlap alone
  int rerank_mask_grow = 0;        // 0: score on the patch grids
  double full_distance_m = 0;      // network within this of its references' mean: trusted
  double zero_distance_m = 0;      // this far or farther: the references' mean; 0: not checked
};

inline constexpr int kMaxRerankCandidates = 1024;
inline constexpr double kMaxRerankSpillWeight = 10;
inline constexpr int kMaxRerankMaskGrow = 64;
inline constexpr double kMaxAgreementDistanceM = 10;

// -1 <= zero_similarity < full_similarity <= 1, 0 <= rerank_candidates <= kMaxRerankCandidates
// 0 <= rerank_spill_weight <= kMaxRerankSpillWeight and 0 <= rerank_mask_grow <=
// kMaxRerankMaskGrow, and 0 <= full_distance_m < zero_distance_m <= kMaxAgreementDistanceM
// unless both are 0, when enabled.
absl::Status ValidateContextGate(const ContextGate& gate);
// A non-zero rerank_spill_weight needs the silhouette encoder's 4-D patches (2 x 2 sub-cells).
absl::Status ValidateSpillLayout(const ContextGate& gate, const v2t::ImageLayout& layout);
// w in [0, 1] for a frame's mean reference similarity and the distance (m) between the network's
// xyz and its references' mean xyz; 1 when the gate is off.
double ContextGateWeight(const ContextGate& gate, double similarity, double distance_m);
// Whether the gate checks the network against its references (zero_distance_m > 0).
bool ChecksAgreement(const ContextGate& gate);

// The mean cosine similarity of a frame's references to it (what the gate reads); 0 for none.
double MeanSimilarity(absl::Span<const Hit> refs);

}  // namespace vicx::calib
