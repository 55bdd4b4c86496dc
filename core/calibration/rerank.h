// The context gate's re-ranking: the references a frame it hands wholly to its references gets,
// chosen among its nearest by cosine by how well their silhouettes cover its own.
//
// Two arms in one pose differ in thickness: the thinner silhouette lies inside the thicker one,
// and cosine prefers references that share coverage, so on a thicker arm it picks references
// nearer the camera (they look bigger). The re-ranking orders a frame's candidates by the overlap
// coefficient of the two silhouettes less a weighted spill, the share of the frame's silhouette
// lying beyond the candidate's grown a little (a smaller, farther arm also lies inside), on the
// store's arm masks where it keeps them (core/encoders/arm_mask.h), else on the encoder's patch
// grids. See ContextGate for the settings.
#pragma once

#include <vector>

#include "absl/types/span.h"
#include "core/calibration/context_gate.h"
#include "core/data/store.h"
#include "core/encoders/encoder.h"

namespace vicx::calib {

// Whether the gate re-ranks on arm masks where the store keeps them (rerank_mask_grow > 0).
bool ReRanksOnMasks(const ContextGate& gate);

// Of `candidates` (a frame's nearest references by cosine, best first), the `k` whose score is
// highest: the overlap of their silhouette with the frame's less rerank_spill_weight times the
// frame's spill beyond theirs, on arm masks when the gate reads them and `frame` carries one on
// the store's grid, else on the patch grids (the encoder's layout). Stable: equal scores keep
// their cosine order.
std::vector<Hit> ReRank(const ContextGate& gate, const v2t::ImageLayout& layout,
                        const ReferenceStore& store, const ImageFeatures& frame,
                        absl::Span<const Hit> candidates, int k);

// How well two patch grids of coverages (values in [0, 1]; negatives count as 0) overlap:
// sum(min(a, b)) / min(sum(a), sum(b)), 1 when the lesser lies wholly inside the greater, 0 when
// either is empty. The re-ranking's overlap where it does not read arm masks.
double CoverageOverlap(absl::Span<const float> a, absl::Span<const float> b);

// The share of `query`'s coverage that lies outside `ref`'s grown by one cell (each cell the
// largest of its 3 x 3 neighbourhood), in [0, 1]: sum(max(q - grown(r), 0)) / sum(q), 0 when the
// query is empty. Both are silhouette patch grids of grid_h x grid_w patches of 2 x 2 sub-cells
// (patch_dim 4), so the cells are those of a 2 grid_h x 2 grid_w grid; negatives count as 0, and
// grids of another length give 0. The re-ranking's spill where it does not read arm masks.
double CoverageSpill(absl::Span<const float> query, absl::Span<const float> ref, int grid_h,
                     int grid_w);

}  // namespace vicx::calib
