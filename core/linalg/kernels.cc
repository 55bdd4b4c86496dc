#include "core/linalg/kernels.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <utility>

#include <Eigen/Core>
#include <unsupported/Eigen/SpecialFunctions>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define VICX_HAVE_X86_KERNELS 1
#endif

namespace vicx::linalg {
namespace {

std::atomic<KernelSet> g_kernel{KernelSet::kAuto};

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Stride = Eigen::OuterStride<>;

void ApplyEigen(const PackedLinear& l, const float* x, int rows, int ldx, float* y, int ldy,
                LinearMode mode) {
  const Eigen::Map<const RowMat, 0, Stride> xm(x, rows, l.in, Stride(ldx));
  const Eigen::Map<const RowMat> wm(l.weight.data(), l.out, l.in);
  Eigen::Map<RowMat, 0, Stride> ym(y, rows, l.out, Stride(ldy));
  const Eigen::Map<const Eigen::RowVectorXf> bm(l.bias.data(), l.out);
  if (mode == LinearMode::kStore) {
    ym.noalias() = xm * wm.transpose();
  } else {
    ym.noalias() += xm * wm.transpose();
  }
  ym.rowwise() += bm;
}

void GeluEigen(float* x, size_t n) {
  constexpr float kInvSqrt2 = 0.70710678118654752440f;
  Eigen::Map<Eigen::ArrayXf> a(x, Eigen::Index(n));
  a = 0.5f * a * (1.0f + (a * kInvSqrt2).erf());
}

// erf for the vector kernels: Abramowitz & Stegun 7.1.26, erf(z) = 1 - poly(t) exp(-z^2) with
// t = 1 / (1 + p z) for z >= 0 (odd symmetry otherwise); |error| <= 1.5e-7. exp by range
// reduction to r in [-ln2/2, ln2/2] and a degree-6 Taylor polynomial (truncation ~1e-7).
constexpr float kErfP = 0.3275911f;
constexpr float kErfA[5] = {0.254829592f, -0.284496736f, 1.421413741f, -1.453152027f, 1.061405429f};
constexpr float kLog2e = 1.44269504088896341f;
constexpr float kLn2Hi = 0.693145751953125f, kLn2Lo = 1.428606765330187e-06f;
constexpr float kExpC[7] = {1.0f, 1.0f, 0.5f, 1.0f / 6, 1.0f / 24, 1.0f / 120, 1.0f / 720};

#ifdef VICX_HAVE_X86_KERNELS

bool CpuHas(KernelSet k) {
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  static const bool avx512 = __builtin_cpu_supports("avx512f");
  return k == KernelSet::kEigen || (k == KernelSet::kAvx2 && avx2) ||
         (k == KernelSet::kAvx512 && avx512);
}

// Row tiles of near-equal size (25 rows at a 12-row limit: 8, 8, 9), so no tile is a lone
// row that reloads the weights for one multiply each.
template <typename F>
void ForEachRowTile(int rows, int max_rows, F&& tile) {
  const int tiles = (rows + max_rows - 1) / max_rows;
  for (int t = 0, r = 0; t < tiles; ++t) {
    const int n = (rows - r) / (tiles - t);
    tile(r, n);
    r += n;
  }
}

// Blocks of at most 96 rows: a block of x (96 x 1280 floats at most here, 480 KB) stays in L2
// while every panel passes over it, instead of all of x once per panel at batch 8.
template <typename F>
void ForEachRowBlock(int rows, F&& block) {
  constexpr int kBlockRows = 96;
  for (int r = 0; r < rows; r += kBlockRows) block(r, std::min(kBlockRows, rows - r));
}

// The tile functions take the same arguments, so that a table indexed by the tile's shape
// dispatches them.
struct TileArgs {
  const float* panel;   // the first panel of the tile
  size_t panel_stride;  // floats from one panel to the next
  const float* bias;
  int in;
  const float* x;
  int ldx;
  float* y;
  int ldy;
  int cols;  // valid output columns in the tile's P * 16
  bool accumulate;
};
using TileFn = void (*)(const TileArgs&);

template <typename Fn, size_t... I>
constexpr auto MakeTable(std::index_sequence<I...>, Fn make) {
  return std::array<TileFn, sizeof...(I)>{make(std::integral_constant<int, int(I) + 1>{})...};
}

// AVX2 + FMA: R rows x one 16-column panel, 2R accumulators and two weight registers (R = 6
// fills 14 of the 16 ymm registers, the classic AVX2 shape). x is broadcast from memory.
template <int R>
__attribute__((target("avx2,fma"))) void TileAvx2(const TileArgs& a) {
  __m256 acc[R][2];
#pragma GCC unroll 16
  for (int r = 0; r < R; ++r) acc[r][0] = acc[r][1] = _mm256_setzero_ps();
  for (int k = 0; k < a.in; ++k) {
    const __m256 w0 = _mm256_loadu_ps(a.panel + k * kPanelWidth);
    const __m256 w1 = _mm256_loadu_ps(a.panel + k * kPanelWidth + 8);
#pragma GCC unroll 16
    for (int r = 0; r < R; ++r) {
      const __m256 xv = _mm256_broadcast_ss(a.x + r * a.ldx + k);
      acc[r][0] = _mm256_fmadd_ps(xv, w0, acc[r][0]);
      acc[r][1] = _mm256_fmadd_ps(xv, w1, acc[r][1]);
    }
  }
  const __m256 b0 = _mm256_loadu_ps(a.bias), b1 = _mm256_loadu_ps(a.bias + 8);
#pragma GCC unroll 16
  for (int r = 0; r < R; ++r) {
    float* dst = a.y + r * a.ldy;
    __m256 v0 = _mm256_add_ps(acc[r][0], b0), v1 = _mm256_add_ps(acc[r][1], b1);
    if (a.cols == kPanelWidth) {
      if (a.accumulate) {
        v0 = _mm256_add_ps(v0, _mm256_loadu_ps(dst));
        v1 = _mm256_add_ps(v1, _mm256_loadu_ps(dst + 8));
      }
      _mm256_storeu_ps(dst, v0);
      _mm256_storeu_ps(dst + 8, v1);
    } else {  // the last panel of a layer whose width is not a multiple of 16
      alignas(32) float tmp[kPanelWidth];
      _mm256_store_ps(tmp, v0);
      _mm256_store_ps(tmp + 8, v1);
      for (int c = 0; c < a.cols; ++c) dst[c] = a.accumulate ? dst[c] + tmp[c] : tmp[c];
    }
  }
}

// AVX-512: R rows x P panels (up to 32 columns), 2R + 3 of the 32 zmm registers at P = 2; the
// tail columns of the last panel are masked.
template <int R, int P>
__attribute__((target("avx512f"))) void TileAvx512(const TileArgs& a) {
  __m512 acc[R][P];
#pragma GCC unroll 16
  for (int r = 0; r < R; ++r) {
#pragma GCC unroll 2
    for (int p = 0; p < P; ++p) acc[r][p] = _mm512_setzero_ps();
  }
  for (int k = 0; k < a.in; ++k) {
    __m512 w[P];
#pragma GCC unroll 2
    for (int p = 0; p < P; ++p)
      w[p] = _mm512_loadu_ps(a.panel + p * a.panel_stride + k * kPanelWidth);
#pragma GCC unroll 16
    for (int r = 0; r < R; ++r) {
      const __m512 xv = _mm512_set1_ps(a.x[r * a.ldx + k]);
#pragma GCC unroll 2
      for (int p = 0; p < P; ++p) acc[r][p] = _mm512_fmadd_ps(xv, w[p], acc[r][p]);
    }
  }
#pragma GCC unroll 2
  for (int p = 0; p < P; ++p) {
    const int cols = std::clamp(a.cols - p * kPanelWidth, 0, kPanelWidth);
    const __mmask16 m = __mmask16((1u << cols) - 1u);
    const __m512 b = _mm512_loadu_ps(a.bias + p * kPanelWidth);
#pragma GCC unroll 16
    for (int r = 0; r < R; ++r) {
      float* dst = a.y + r * a.ldy + p * kPanelWidth;
      __m512 v = _mm512_add_ps(acc[r][p], b);
      if (a.accumulate) v = _mm512_add_ps(v, _mm512_maskz_loadu_ps(m, dst));
      _mm512_mask_storeu_ps(dst, m, v);
    }
  }
}

__attribute__((target("avx512f"))) __m512 GeluAvx512(__m512 x) {
  const __m512 z = _mm512_abs_ps(_mm512_mul_ps(x, _mm512_set1_ps(0.70710678118654752440f)));
  const __m512 t = _mm512_div_ps(_mm512_set1_ps(1.0f),
                                 _mm512_fmadd_ps(_mm512_set1_ps(kErfP), z, _mm512_set1_ps(1.0f)));
  __m512 poly = _mm512_set1_ps(kErfA[4]);
  for (int i = 3; i >= 0; --i) poly = _mm512_fmadd_ps(poly, t, _mm512_set1_ps(kErfA[i]));
  poly = _mm512_mul_ps(poly, t);
  // exp(-z^2), -z^2 clamped where exp underflows (erf is 1 to float precision long before).
  // The maskz forms with every lane set: GCC 12's unmasked max/roundscale/scalef read an
  // "undefined" vector and warn under -Wall.
  constexpr __mmask16 kAll = 0xFFFF;
  const __m512 u = _mm512_maskz_max_ps(
      kAll, _mm512_sub_ps(_mm512_setzero_ps(), _mm512_mul_ps(z, z)), _mm512_set1_ps(-87.0f));
  const __m512 k = _mm512_maskz_roundscale_ps(kAll, _mm512_mul_ps(u, _mm512_set1_ps(kLog2e)),
                                              _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m512 r = _mm512_fnmadd_ps(k, _mm512_set1_ps(kLn2Hi), u);
  r = _mm512_fnmadd_ps(k, _mm512_set1_ps(kLn2Lo), r);
  __m512 e = _mm512_set1_ps(kExpC[6]);
  for (int i = 5; i >= 0; --i) e = _mm512_fmadd_ps(e, r, _mm512_set1_ps(kExpC[i]));
  e = _mm512_maskz_scalef_ps(kAll, e, k);
  const __m512 erf_abs = _mm512_fnmadd_ps(poly, e, _mm512_set1_ps(1.0f));  // erf(|x| / sqrt 2)
  // 0.5 x (1 + erf(x / sqrt 2)) = 0.5 (x + |x| erf(|x| / sqrt 2)), erf being odd.
  return _mm512_mul_ps(_mm512_set1_ps(0.5f), _mm512_fmadd_ps(_mm512_abs_ps(x), erf_abs, x));
}

__attribute__((target("avx512f"))) void GeluInPlaceAvx512(float* x, size_t n) {
  size_t i = 0;
  for (; i + 16 <= n; i += 16) _mm512_storeu_ps(x + i, GeluAvx512(_mm512_loadu_ps(x + i)));
  if (i < n) {
    const __mmask16 m = __mmask16((1u << (n - i)) - 1u);
    _mm512_mask_storeu_ps(x + i, m, GeluAvx512(_mm512_maskz_loadu_ps(m, x + i)));
  }
}

__attribute__((target("avx2,fma"))) __m256 GeluAvx2(__m256 x) {
  const __m256 sign = _mm256_set1_ps(-0.0f);
  const __m256 ax = _mm256_andnot_ps(sign, x);
  const __m256 z = _mm256_mul_ps(ax, _mm256_set1_ps(0.70710678118654752440f));
  const __m256 t = _mm256_div_ps(_mm256_set1_ps(1.0f),
                                 _mm256_fmadd_ps(_mm256_set1_ps(kErfP), z, _mm256_set1_ps(1.0f)));
  __m256 poly = _mm256_set1_ps(kErfA[4]);
  for (int i = 3; i >= 0; --i) poly = _mm256_fmadd_ps(poly, t, _mm256_set1_ps(kErfA[i]));
  poly = _mm256_mul_ps(poly, t);
  const __m256 u = _mm256_max_ps(_mm256_sub_ps(_mm256_setzero_ps(), _mm256_mul_ps(z, z)),
                                 _mm256_set1_ps(-87.0f));
  const __m256 k = _mm256_round_ps(_mm256_mul_ps(u, _mm256_set1_ps(kLog2e)),
                                   _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  __m256 r = _mm256_fnmadd_ps(k, _mm256_set1_ps(kLn2Hi), u);
  r = _mm256_fnmadd_ps(k, _mm256_set1_ps(kLn2Lo), r);
  __m256 e = _mm256_set1_ps(kExpC[6]);
  for (int i = 5; i >= 0; --i) e = _mm256_fmadd_ps(e, r, _mm256_set1_ps(kExpC[i]));
  // 2^k into the exponent bits (k >= -126 here, so the result is a normal float).
  const __m256i bits =
      _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(k), _mm256_set1_epi32(127)), 23);
  e = _mm256_mul_ps(e, _mm256_castsi256_ps(bits));
  const __m256 erf_abs = _mm256_fnmadd_ps(poly, e, _mm256_set1_ps(1.0f));
  return _mm256_mul_ps(_mm256_set1_ps(0.5f), _mm256_fmadd_ps(ax, erf_abs, x));
}

__attribute__((target("avx2,fma"))) void GeluInPlaceAvx2(float* x, size_t n) {
  size_t i = 0;
  for (; i + 8 <= n; i += 8) _mm256_storeu_ps(x + i, GeluAvx2(_mm256_loadu_ps(x + i)));
  if (i < n) {
    alignas(32) float tmp[8] = {};
    std::copy(x + i, x + n, tmp);
    _mm256_store_ps(tmp, GeluAvx2(_mm256_load_ps(tmp)));
    std::copy(tmp, tmp + (n - i), x + i);
  }
}

constexpr int kAvx2Rows = 6, kAvx512Rows = 12;

__attribute__((target("avx2,fma"))) void ApplyAvx2(const PackedLinear& l, const float* x, int rows,
                                                   int ldx, float* y, int ldy, LinearMode mode) {
  static constexpr auto kTiles = MakeTable(std::make_index_sequence<kAvx2Rows>{}, [](auto r) {
    return TileFn(&TileAvx2<decltype(r)::value>);
  });
  const size_t stride = size_t(l.in) * kPanelWidth;
  const int panels = (l.out + kPanelWidth - 1) / kPanelWidth;
  // Within a block, panel-major: one panel (in x 16 floats: 8 KB at in = 128) stays in L1
  // while every row tile passes over it.
  ForEachRowBlock(rows, [&](int r0, int block) {
    for (int p = 0; p < panels; ++p) {
      const int c0 = p * kPanelWidth;
      ForEachRowTile(block, kAvx2Rows, [&](int r, int n) {
        kTiles[size_t(n - 1)]({l.panels.data() + size_t(p) * stride, stride, l.bias.data() + c0,
                               l.in, x + size_t(r0 + r) * ldx, ldx, y + size_t(r0 + r) * ldy + c0,
                               ldy, std::min(kPanelWidth, l.out - c0),
                               mode == LinearMode::kAccumulate});
      });
    }
  });
}

__attribute__((target("avx512f"))) void ApplyAvx512(const PackedLinear& l, const float* x, int rows,
                                                    int ldx, float* y, int ldy, LinearMode mode) {
  static constexpr auto kOne = MakeTable(std::make_index_sequence<kAvx512Rows>{}, [](auto r) {
    return TileFn(&TileAvx512<decltype(r)::value, 1>);
  });
  static constexpr auto kTwo = MakeTable(std::make_index_sequence<kAvx512Rows>{}, [](auto r) {
    return TileFn(&TileAvx512<decltype(r)::value, 2>);
  });
  const size_t stride = size_t(l.in) * kPanelWidth;
  const int panels = (l.out + kPanelWidth - 1) / kPanelWidth;
  ForEachRowBlock(rows, [&](int r0, int block) {
    for (int p = 0; p < panels; p += 2) {
      const int c0 = p * kPanelWidth;
      const auto& tiles = p + 1 < panels ? kTwo : kOne;
      ForEachRowTile(block, kAvx512Rows, [&](int r, int n) {
        tiles[size_t(n - 1)]({l.panels.data() + size_t(p) * stride, stride, l.bias.data() + c0,
                              l.in, x + size_t(r0 + r) * ldx, ldx, y + size_t(r0 + r) * ldy + c0,
                              ldy, std::min(2 * kPanelWidth, l.out - c0),
                              mode == LinearMode::kAccumulate});
      });
    }
  });
}

#else

bool CpuHas(KernelSet k) { return k == KernelSet::kEigen; }

#endif  // VICX_HAVE_X86_KERNELS

KernelSet Resolve() {
  const KernelSet k = g_kernel.load(std::memory_order_relaxed);
  if (k != KernelSet::kAuto) return CpuHas(k) ? k : KernelSet::kEigen;
  for (KernelSet best : {KernelSet::kAvx512, KernelSet::kAvx2}) {
    if (CpuHas(best)) return best;
  }
  return KernelSet::kEigen;
}

}  // namespace

PackedLinear PackLinear(const float* w, int ldw, const float* b, int out, int in) {
  PackedLinear l;
  l.in = in;
  l.out = out;
  const int panels = (out + kPanelWidth - 1) / kPanelWidth;
  l.panels.assign(size_t(panels) * size_t(in) * kPanelWidth, 0.0f);
  l.bias.assign(size_t(panels) * kPanelWidth, 0.0f);
  l.weight.resize(size_t(out) * size_t(in));
  for (int o = 0; o < out; ++o) {
    const float* row = w + size_t(o) * size_t(ldw);
    std::copy_n(row, in, l.weight.data() + size_t(o) * size_t(in));
    float* panel = l.panels.data() + size_t(o / kPanelWidth) * size_t(in) * kPanelWidth;
    for (int k = 0; k < in; ++k) panel[size_t(k) * kPanelWidth + size_t(o % kPanelWidth)] = row[k];
    if (b != nullptr) l.bias[size_t(o)] = b[o];
  }
  return l;
}

void ApplyLinear(const PackedLinear& l, const float* x, int rows, int ldx, float* y, int ldy,
                 LinearMode mode) {
  if (rows <= 0 || l.out <= 0) return;
  switch (Resolve()) {
#ifdef VICX_HAVE_X86_KERNELS
    case KernelSet::kAvx512:
      return ApplyAvx512(l, x, rows, ldx, y, ldy, mode);
    case KernelSet::kAvx2:
      return ApplyAvx2(l, x, rows, ldx, y, ldy, mode);
#endif
    default:
      return ApplyEigen(l, x, rows, ldx, y, ldy, mode);
  }
}

void GeluInPlace(float* x, size_t n) {
  switch (Resolve()) {
#ifdef VICX_HAVE_X86_KERNELS
    case KernelSet::kAvx512:
      return GeluInPlaceAvx512(x, n);
    case KernelSet::kAvx2:
      return GeluInPlaceAvx2(x, n);
#endif
    default:
      return GeluEigen(x, n);
  }
}

bool KernelSetAvailable(KernelSet k) { return k == KernelSet::kAuto || CpuHas(k); }

void SetKernelSet(KernelSet k) { g_kernel.store(k, std::memory_order_relaxed); }

const char* ActiveKernelSet() {
  switch (Resolve()) {
    case KernelSet::kAvx512:
      return "avx512";
    case KernelSet::kAvx2:
      return "avx2-fma";
    default:
      return "eigen";
  }
}

}  // namespace vicx::linalg
