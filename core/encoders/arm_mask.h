// Arm masks: which cells of a fine grid over an arm-only frame are robot, bit-packed, and the
// silhouette comparison the context gate's re-ranking makes with them.
//
// The encoders' coverage grids (the silhouette encoder's finest is 32 x 32, 7 pixels a cell at
// 224 px) are too coarse to tell a reference a few centimetres farther from the camera, which
// is a few pixels smaller, from the same pose. A store can keep every entry's mask on a finer
// grid (`vicx index build --arm-mask-size`), one bit a cell, and a frame's mask is made the same
// way when it is translated; the re-ranking (core/translator/translator.h) then scores its
// candidates on these masks instead of the patch grids. Plain data, no allocation per comparison.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/image/image.h"

namespace vicx {

// Largest mask side a store accepts (a 224 px frame at one cell a pixel is 224).
inline constexpr int kMaxArmMaskSize = 1024;

struct ArmMask {
  int width = 0, height = 0;
  std::vector<uint64_t> bits;  // row-major, each row padded to whole 64-bit words (bit x % 64
                               // of word x / 64); padding bits are 0
  bool empty() const { return bits.empty(); }
};

// 64-bit words one row of a mask `width` cells wide takes.
inline int ArmMaskWordsPerRow(int width) { return (width + 63) / 64; }
// Words a whole width x height mask takes.
inline size_t ArmMaskWords(int width, int height) {
  return size_t(ArmMaskWordsPerRow(width)) * size_t(height);
}

// The mask of `arm_only` (robot pixels on black) on a width x height grid: a cell is set when
// at least half of the frame's area under it is robot pixels (a channel above the encoders'
// threshold), or, on a grid as fine as the frame or finer, when the pixel under its centre is.
// Any frame size; sides within 1..kMaxArmMaskSize.
absl::StatusOr<ArmMask> MakeArmMask(const Image& arm_only, int width, int height);

// Scores candidate masks against one frame's mask (all of the frame's size), reusing its
// buffers: the re-ranking makes one per stranger frame and asks it about 200 candidates. The
// frame's mask must outlive the scorer.
class ArmMaskScorer {
 public:
  // `grow`: cells the candidate is grown by (a disc of that radius) before the spill; 0..64.
  ArmMaskScorer(const ArmMask& query, int grow);
  ArmMaskScorer(ArmMask&&, int) = delete;  // it keeps a reference to the frame's mask

  // sum(q & r) / min(sum(q), sum(r)): 1 when the lesser lies wholly inside the greater, 0 when
  // either is empty. `ref` holds ArmMaskWords of the query's size.
  double Overlap(absl::Span<const uint64_t> ref) const;
  // The share of the frame's cells farther than `grow` cells from every cell of `ref`: a
  // thinner arm in the same pose spills nothing, a smaller one (farther from the camera) does.
  // 0 for an empty frame.
  double Spill(absl::Span<const uint64_t> ref);

 private:
  const ArmMask& query_;
  int grow_, words_;
  int64_t query_count_ = 0;
  int first_row_ = 1 << 30, last_row_ = -1;  // the frame's rows with cells set
  std::vector<int> reach_;       // per row offset -grow..grow: the disc's half-width there
  std::vector<uint64_t> wide_;   // planes 0..grow: the candidate's rows grown sideways
  std::vector<uint64_t> grown_;  // the grown candidate over the frame's rows
};

}  // namespace vicx
