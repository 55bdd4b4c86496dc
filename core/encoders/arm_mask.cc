#include "core/encoders/arm_mask.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <type_traits>

#include "absl/strings/str_cat.h"
#include "core/encoders/pixel_grids.h"

namespace vicx {

absl::StatusOr<ArmMask> MakeArmMask(const Image& arm_only, int width, int height) {
  if (width < 1 || width > kMaxArmMaskSize || height < 1 || height > kMaxArmMaskSize) {
    return absl::InvalidArgumentError(absl::StrCat("arm mask size ", width, " x ", height,
                                                   " is not within 1..", kMaxArmMaskSize));
  }
  if (arm_only.width < 1 || arm_only.height < 1 ||
      (arm_only.channels != 1 && arm_only.channels != 3) ||
      arm_only.pixels.size() != size_t(arm_only.width) * arm_only.height * arm_only.channels) {
    return absl::InvalidArgumentError("arm mask input must be an RGB or gray image");
  }
  ArmMask m;
  m.width = width;
  m.height = height;
  const int words = ArmMaskWordsPerRow(width);
  m.bits.assign(ArmMaskWords(width, height), 0);
  auto set = [&](int x, int y) { m.bits[size_t(y) * words + x / 64] |= uint64_t{1} << (x % 64); };
  if (width >= arm_only.width || height >= arm_only.height) {
    // At most about a pixel a cell (a pixel a cell is the default): each cell takes the pixel
    // under its centre. Box coverage would leave the cells between pixels empty.
    const int c = arm_only.channels;
    std::vector<size_t> column(static_cast<size_t>(width));  // byte offset of each cell's pixel
    for (int x = 0; x < width; ++x)
      column[size_t(x)] = size_t((2 * int64_t(x) + 1) * arm_only.width / (2 * width)) * c;
    for (int y = 0; y < height; ++y) {
      const uint8_t* row = arm_only.row(int((2 * int64_t(y) + 1) * arm_only.height / (2 * height)));
      for (int x = 0; x < width; ++x) {
        const uint8_t* p = row + column[size_t(x)];
        int v = p[0];
        for (int k = 1; k < c; ++k) v = std::max<int>(v, p[k]);
        if (v > encoders::kMaskThreshold) set(x, y);
      }
    }
    return m;
  }
  const std::vector<float> cover = encoders::MaskCoverage(arm_only, width, height);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      if (cover[size_t(y) * width + x] >= 0.5f) set(x, y);
    }
  }
  return m;
}

namespace {

// Set bits of a, of a & b, or of a & ~b over n words. The build targets baseline x86-64, where
// std::popcount is a library call (a seventh of the re-ranking's time went to it), so the loop
// is compiled a second time for CPUs with the POPCNT instruction and picked at run time.
enum class BitOp { kA, kAnd, kAndNot };

template <BitOp op>
[[gnu::always_inline]] inline int64_t SumBits(const uint64_t* a, const uint64_t* b, size_t n) {
  int64_t s = 0;
  for (size_t i = 0; i < n; ++i) {
    if constexpr (op == BitOp::kA) s += std::popcount(a[i]);
    if constexpr (op == BitOp::kAnd) s += std::popcount(a[i] & b[i]);
    if constexpr (op == BitOp::kAndNot) s += std::popcount(a[i] & ~b[i]);
  }
  return s;
}

#if defined(__x86_64__)
template <BitOp op>
__attribute__((target("popcnt"))) int64_t SumBitsPopcnt(const uint64_t* a, const uint64_t* b,
                                                        size_t n) {
  return SumBits<op>(a, b, n);
}
#endif

template <BitOp op>
int64_t Bits(const uint64_t* a, const uint64_t* b, size_t n) {
#if defined(__x86_64__)
  static const bool popcnt = __builtin_cpu_supports("popcnt");
  if (popcnt) return SumBitsPopcnt<op>(a, b, n);
#endif
  return SumBits<op>(a, b, n);
}

int64_t Count(absl::Span<const uint64_t> bits) {
  return Bits<BitOp::kA>(bits.data(), nullptr, bits.size());
}

}  // namespace

ArmMaskScorer::ArmMaskScorer(const ArmMask& query, int grow)
    : query_(query),
      grow_(std::clamp(grow, 0, 64)),
      words_(ArmMaskWordsPerRow(query.width)),
      query_count_(Count(query.bits)) {
  for (int dy = -grow_; dy <= grow_; ++dy)
    reach_.push_back(int(std::floor(std::sqrt(double(grow_ * grow_ - dy * dy)))));
  for (int y = 0; y < query.height && !query.bits.empty(); ++y) {
    for (int k = 0; k < words_; ++k) {
      if (query.bits[size_t(y) * words_ + k] == 0) continue;
      first_row_ = std::min(first_row_, y);
      last_row_ = std::max(last_row_, y);
    }
  }
}

double ArmMaskScorer::Overlap(absl::Span<const uint64_t> ref) const {
  if (ref.size() != query_.bits.size()) return 0.0;
  const int64_t both = Bits<BitOp::kAnd>(query_.bits.data(), ref.data(), ref.size());
  const int64_t lesser = std::min(query_count_, Count(ref));
  return lesser > 0 ? double(both) / double(lesser) : 0.0;
}

namespace {

// The frame cells of rows [first, last] farther than `grow` cells from every cell of `ref`, for
// masks of h rows of W words (W = 0: of `words`, known only at run time; the grids the project
// builds get a compile-time W so the word loops unroll into registers). `wide` holds grow + 1
// planes of h rows, `grown` last - first + 1 rows.
template <int W>
int64_t SpilledCells(const uint64_t* ref, const uint64_t* query, int h, int words, int first,
                     int last, int grow, const int* reach, uint64_t last_word,
                     uint64_t* __restrict wide, uint64_t* __restrict grown) {
  const int w = W > 0 ? W : words;
  const size_t plane = size_t(h) * size_t(w);
  // Plane d: the reference's rows grown sideways by d cells (bits shifted both ways, the carry
  // crossing word boundaries, the padding cleared). Only rows within `grow` of the frame's can
  // reach its cells.
  const int y0 = std::max(0, first - grow), y1 = std::min(h - 1, last + grow);
  for (int y = y0; y <= y1; ++y) {
    const uint64_t* r = ref + size_t(y) * w;
    uint64_t* p = wide + size_t(y) * w;
    for (int k = 0; k < w; ++k) p[k] = r[k];
    p[w - 1] &= last_word;  // a corrupt reference's padding must not shift into the mask
    for (int d = 1; d <= grow; ++d, p += plane) {
      uint64_t* c = p + plane;
      for (int k = 0; k < w; ++k) {
        const uint64_t up = (p[k] << 1) | (k > 0 ? p[k - 1] >> 63 : 0);
        const uint64_t down = (p[k] >> 1) | (k + 1 < w ? p[k + 1] << 63 : 0);
        c[k] = p[k] | up | down;
      }
      c[w - 1] &= last_word;
    }
  }
  // A frame cell lies within `grow` cells of the reference when some row dy away holds a
  // reference cell within the disc's half-width at dy of its column.
  for (int y = first; y <= last; ++y) {
    uint64_t* g = grown + size_t(y - first) * w;
    const int dy0 = std::max(-grow, -y), dy1 = std::min(grow, h - 1 - y);
    for (int k = 0; k < w; ++k) g[k] = 0;
    for (int dy = dy0; dy <= dy1; ++dy) {
      const uint64_t* r = wide + plane * size_t(reach[dy + grow]) + size_t(y + dy) * w;
      for (int k = 0; k < w; ++k) g[k] |= r[k];
    }
  }
  return Bits<BitOp::kAndNot>(query + size_t(first) * w, grown,
                              size_t(last - first + 1) * size_t(w));
}

}  // namespace

double ArmMaskScorer::Spill(absl::Span<const uint64_t> ref) {
  if (query_count_ == 0 || ref.size() != query_.bits.size()) return 0.0;
  const int h = query_.height, w = words_;
  const int width_bits = query_.width % 64;
  const uint64_t last_word = width_bits == 0 ? ~uint64_t{0} : (uint64_t{1} << width_bits) - 1;
  wide_.resize(size_t(h) * size_t(w) * size_t(grow_ + 1));
  grown_.resize(size_t(last_row_ - first_row_ + 1) * size_t(w));
  auto run = [&](auto words_per_row) {
    return SpilledCells<decltype(words_per_row)::value>(ref.data(), query_.bits.data(), h, w,
                                                        first_row_, last_row_, grow_, reach_.data(),
                                                        last_word, wide_.data(), grown_.data());
  };
  // Rows of 4 words are the default 224 cells, of 2 the 112 ones; other grids run the generic loop.
  const int64_t spilled = w == 4   ? run(std::integral_constant<int, 4>())
                          : w == 2 ? run(std::integral_constant<int, 2>())
                                   : run(std::integral_constant<int, 0>());
  return double(spilled) / double(query_count_);
}

}  // namespace vicx
