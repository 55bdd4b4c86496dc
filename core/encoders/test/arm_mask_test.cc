#include "core/encoders/arm_mask.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/base/rng.h"

namespace vicx {
namespace {

// A mask from a predicate over cells.
template <typename F>
ArmMask MaskOf(int w, int h, F set) {
  ArmMask m;
  m.width = w;
  m.height = h;
  m.bits.assign(ArmMaskWords(w, h), 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (set(x, y)) m.bits[size_t(y) * ArmMaskWordsPerRow(w) + x / 64] |= uint64_t{1} << (x % 64);
    }
  }
  return m;
}

bool At(const ArmMask& m, int x, int y) {
  return (m.bits[size_t(y) * ArmMaskWordsPerRow(m.width) + x / 64] >> (x % 64)) & 1;
}

// The spill by its definition: frame cells with no reference cell within the disc of radius g
// (the disc's half-width at row offset dy is floor(sqrt(g^2 - dy^2))).
double BruteSpill(const ArmMask& q, const ArmMask& r, int g) {
  int64_t total = 0, out = 0;
  for (int y = 0; y < q.height; ++y) {
    for (int x = 0; x < q.width; ++x) {
      if (!At(q, x, y)) continue;
      ++total;
      bool near = false;
      for (int dy = -g; dy <= g && !near; ++dy) {
        const int reach = int(std::floor(std::sqrt(double(g * g - dy * dy))));
        for (int dx = -reach; dx <= reach && !near; ++dx) {
          const int xx = x + dx, yy = y + dy;
          near = xx >= 0 && yy >= 0 && xx < r.width && yy < r.height && At(r, xx, yy);
        }
      }
      out += !near;
    }
  }
  return total > 0 ? double(out) / double(total) : 0.0;
}

TEST(ArmMask, CellsAreSetWhereHalfTheirPixelsAreRobot) {
  Image img(8, 4, 3);
  // Robot pixels: columns 0-3 of every row, and (6, 0) alone; one gray (dim) pixel at (5, 3).
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 4; ++x) img.row(y)[3 * x] = 200;
  }
  img.row(0)[3 * 6 + 1] = 255;
  img.row(3)[3 * 5 + 2] = 10;       // below the encoders' threshold: background
  auto m = MakeArmMask(img, 4, 2);  // 2 x 2 pixels a cell
  ASSERT_TRUE(m.ok()) << m.status();
  ASSERT_EQ(m->bits.size(), 2u);
  for (int y = 0; y < 2; ++y) {
    for (int x = 0; x < 4; ++x) EXPECT_EQ(At(*m, x, y), x < 2) << x << "," << y;  // (3, 0): 1/4
  }
  // One pixel a cell is the mask itself.
  auto full = MakeArmMask(img, 8, 4);
  ASSERT_TRUE(full.ok());
  EXPECT_TRUE(At(*full, 6, 0));
  EXPECT_FALSE(At(*full, 5, 3));
  EXPECT_FALSE(MakeArmMask(img, 0, 4).ok());
  EXPECT_FALSE(MakeArmMask(img, 8, kMaxArmMaskSize + 1).ok());
  EXPECT_FALSE(MakeArmMask(Image(), 8, 8).ok());
}

TEST(ArmMask, AGridFinerThanTheFrameTakesThePixelUnderEachCell) {
  Image img(4, 2, 3);
  img.row(0)[3 * 1] = 255;          // pixel (1, 0)
  img.row(1)[3 * 3] = 255;          // pixel (3, 1)
  auto m = MakeArmMask(img, 8, 6);  // 2 x 3 cells a pixel
  ASSERT_TRUE(m.ok()) << m.status();
  for (int y = 0; y < 6; ++y) {
    for (int x = 0; x < 8; ++x) {
      const bool want = (x / 2 == 1 && y / 3 == 0) || (x / 2 == 3 && y / 3 == 1);
      EXPECT_EQ(At(*m, x, y), want) << x << "," << y;
    }
  }
}

TEST(ArmMask, RowsArePaddedToWholeWordsWithZeros) {
  Image img(130, 2, 1);
  std::fill(img.pixels.begin(), img.pixels.end(), uint8_t{255});
  auto m = MakeArmMask(img, 130, 2);
  ASSERT_TRUE(m.ok());
  ASSERT_EQ(ArmMaskWordsPerRow(130), 3);
  ASSERT_EQ(m->bits.size(), 6u);
  EXPECT_EQ(m->bits[0], ~uint64_t{0});
  EXPECT_EQ(m->bits[2], uint64_t{3});  // cells 128 and 129 only
}

TEST(ArmMaskScorer, OverlapIsTheLessersShareInsideTheGreater) {
  const ArmMask big = MaskOf(70, 3, [](int x, int) { return x < 40; });
  const ArmMask inside = MaskOf(70, 3, [](int x, int y) { return x >= 10 && x < 20 && y == 1; });
  const ArmMask half = MaskOf(70, 3, [](int x, int) { return x >= 30 && x < 50; });
  const ArmMask none = MaskOf(70, 3, [](int, int) { return false; });
  EXPECT_EQ(ArmMaskScorer(big, 0).Overlap(inside.bits), 1.0);
  EXPECT_EQ(ArmMaskScorer(inside, 0).Overlap(big.bits), 1.0);
  EXPECT_DOUBLE_EQ(ArmMaskScorer(big, 0).Overlap(half.bits), 0.5);
  EXPECT_EQ(ArmMaskScorer(big, 0).Overlap(none.bits), 0.0);
  EXPECT_EQ(ArmMaskScorer(none, 0).Overlap(big.bits), 0.0);
  EXPECT_EQ(ArmMaskScorer(big, 0).Overlap(std::vector<uint64_t>(2, ~uint64_t{0})), 0.0);
}

TEST(ArmMaskScorer, SpillIsTheFrameBeyondTheGrownReference) {
  // A thin bar inside a thick one spills nothing once grown by the difference; a shorter bar
  // (a smaller arm) spills the frame's part beyond its end.
  const ArmMask thick = MaskOf(100, 20, [](int x, int y) { return x < 80 && y >= 5 && y < 15; });
  const ArmMask thin = MaskOf(100, 20, [](int x, int y) { return x < 80 && y >= 8 && y < 12; });
  const ArmMask shorter = MaskOf(100, 20, [](int x, int y) { return x < 60 && y >= 8 && y < 12; });
  EXPECT_EQ(ArmMaskScorer(thick, 3).Spill(thin.bits), 0.0);
  EXPECT_GT(ArmMaskScorer(thick, 2).Spill(thin.bits), 0.0);
  // Beyond column 62 (60 + the grow of 3, less a cell for the rows at the disc's edge): about
  // 17 of the frame's 80 columns.
  const double s = ArmMaskScorer(thick, 3).Spill(shorter.bits);
  EXPECT_NEAR(s, 17.0 / 80.0, 0.02);
  EXPECT_DOUBLE_EQ(s, BruteSpill(thick, shorter, 3));
  EXPECT_EQ(ArmMaskScorer(thin, 3).Spill(thick.bits), 0.0);  // one-sided: a bigger reference
  const ArmMask none = MaskOf(100, 20, [](int, int) { return false; });
  EXPECT_EQ(ArmMaskScorer(none, 3).Spill(thick.bits), 0.0);                 // an empty frame
  EXPECT_EQ(ArmMaskScorer(thick, 3).Spill(none.bits), 1.0);                 // nothing to lie within
  EXPECT_EQ(ArmMaskScorer(thick, 3).Spill(std::vector<uint64_t>(3)), 0.0);  // another size
}

TEST(ArmMaskScorer, SpillEqualsBruteForceOnRandomMasksAcrossWordBoundaries) {
  Rng rng(7);
  for (int trial = 0; trial < 40; ++trial) {
    const int w = 1 + int(rng.Uniform(0, 320)), h = 1 + int(rng.Uniform(0, 30));  // 1..5 words
    const int g = int(rng.Uniform(0, 8));
    const double pq = rng.Uniform(0.05, 0.6), pr = rng.Uniform(0.01, 0.3);
    const ArmMask q = MaskOf(w, h, [&](int, int) { return rng.Uniform(0, 1) < pq; });
    const ArmMask r = MaskOf(w, h, [&](int, int) { return rng.Uniform(0, 1) < pr; });
    const ArmMask sparse = MaskOf(w, h, [&](int, int) { return rng.Uniform(0, 1) < 0.02; });
    ArmMaskScorer scorer(q, g);
    EXPECT_DOUBLE_EQ(scorer.Spill(r.bits), BruteSpill(q, r, g)) << w << "x" << h << " g" << g;
    // The same scorer again, after a denser reference: nothing of it is left in the buffers.
    EXPECT_DOUBLE_EQ(scorer.Spill(sparse.bits), BruteSpill(q, sparse, g)) << w << "x" << h;
  }
}

}  // namespace
}  // namespace vicx
