#include "core/linalg/conv2d.h"

#include <algorithm>

namespace vicx::linalg {

Conv2d PackConv2d(const Conv2dShape& s, const float* w, const float* b) {
  const int k = s.kernel, cols = s.in * k * k;
  std::vector<float> reordered(size_t(s.out) * cols);
  for (int o = 0; o < s.out; ++o)
    for (int ci = 0; ci < s.in; ++ci)
      for (int ky = 0; ky < k; ++ky)
        for (int kx = 0; kx < k; ++kx) {
          reordered[size_t(o) * cols + size_t((ky * k + kx) * s.in + ci)] =
              w[((size_t(o) * s.in + ci) * k + ky) * k + kx];
        }
  return Conv2d{s, PackLinear(reordered.data(), cols, b, s.out, cols)};
}

void ApplyConv2d(const Conv2d& l, bool relu, const std::vector<float>& x, int h, int w,
                 std::vector<float>* y, int* out_h, int* out_w, std::vector<float>* cols) {
  const int k = l.shape.kernel, s = l.shape.stride, pad = k / 2, c = l.shape.in;
  const int oh = (h + 2 * pad - k) / s + 1, ow = (w + 2 * pad - k) / s + 1;
  const int row = c * k * k, n = oh * ow;
  if (k == 1 && s == 1) {
    // A 1 x 1 convolution is the linear layer on the map itself.
    y->resize(size_t(n) * l.shape.out);
    ApplyLinear(l.packed, x.data(), n, c, y->data(), l.shape.out, LinearMode::kStore);
  } else {
    cols->assign(size_t(n) * row, 0.f);
    for (int oy = 0; oy < oh; ++oy) {
      for (int ox = 0; ox < ow; ++ox) {
        float* dst = &(*cols)[size_t(oy * ow + ox) * row];
        for (int ky = 0; ky < k; ++ky) {
          const int iy = oy * s + ky - pad;
          if (iy < 0 || iy >= h) continue;
          for (int kx = 0; kx < k; ++kx) {
            const int ix = ox * s + kx - pad;
            if (ix < 0 || ix >= w) continue;
            std::copy_n(&x[(size_t(iy) * w + ix) * c], c, dst + (ky * k + kx) * c);
          }
        }
      }
    }
    y->resize(size_t(n) * l.shape.out);
    ApplyLinear(l.packed, cols->data(), n, row, y->data(), l.shape.out, LinearMode::kStore);
  }
  if (relu) {
    for (float& v : *y) v = std::max(v, 0.f);
  }
  *out_h = oh;
  *out_w = ow;
}

std::vector<float> Upsample2Nearest(const std::vector<float>& x, int h, int w, int c) {
  std::vector<float> out(size_t(c) * 4 * h * w);
  for (int y = 0; y < 2 * h; ++y)
    for (int xx = 0; xx < 2 * w; ++xx)
      std::copy_n(&x[(size_t(y / 2) * w + xx / 2) * c], c, &out[(size_t(y) * 2 * w + xx) * c]);
  return out;
}

}  // namespace vicx::linalg
