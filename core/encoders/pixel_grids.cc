#include "core/encoders/pixel_grids.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace vicx::encoders {
namespace {

// Box-averages f(pixel) over the cells of an out_w x out_h grid (cells cover whole pixels
// proportionally, so any input size maps to the same grid).
template <typename F>
std::vector<float> BoxAverage(const Image& img, int out_w, int out_h, F f) {
  std::vector<float> sum(size_t(out_w) * out_h, 0.f), area(size_t(out_w) * out_h, 0.f);
  for (int y = 0; y < img.height; ++y) {
    const int cy = std::min(out_h - 1, y * out_h / img.height);
    const uint8_t* row = img.row(y);
    for (int x = 0; x < img.width; ++x) {
      const int cx = std::min(out_w - 1, x * out_w / img.width);
      const size_t c = size_t(cy) * out_w + cx;
      sum[c] += f(row + size_t(x) * img.channels);
      area[c] += 1.f;
    }
  }
  for (size_t i = 0; i < sum.size(); ++i) sum[i] = area[i] > 0 ? sum[i] / area[i] : 0.f;
  return sum;
}

}  // namespace

std::vector<float> MaskCoverage(const Image& img, int out_w, int out_h) {
  // BoxAverage's cells, counted in integers: every term is 0 or 1, so the float sums there are
  // exact counts and this gives the same grid bit for bit, without a division per pixel.
  const int c = img.channels;
  std::vector<int> cell_x(size_t(img.width)), cols(size_t(out_w), 0), rows(size_t(out_h), 0);
  for (int x = 0; x < img.width; ++x)
    ++cols[size_t(cell_x[size_t(x)] = std::min(out_w - 1, x * out_w / img.width))];
  std::vector<int32_t> count(size_t(out_w) * out_h, 0);
  for (int y = 0; y < img.height; ++y) {
    const int cy = std::min(out_h - 1, y * out_h / img.height);
    ++rows[size_t(cy)];
    const uint8_t* row = img.row(y);
    int32_t* cell = &count[size_t(cy) * out_w];
    if (c == 1) {
      for (int x = 0; x < img.width; ++x) cell[cell_x[size_t(x)]] += row[x] > kMaskThreshold;
    } else {
      for (int x = 0; x < img.width; ++x) {
        const uint8_t* p = row + size_t(x) * c;
        int m = p[0];
        for (int k = 1; k < c; ++k) m = std::max<int>(m, p[k]);
        cell[cell_x[size_t(x)]] += m > kMaskThreshold;
      }
    }
  }
  std::vector<float> out(count.size(), 0.f);
  for (int cy = 0; cy < out_h; ++cy) {
    for (int cx = 0; cx < out_w; ++cx) {
      const size_t i = size_t(cy) * out_w + cx;
      const float area = float(rows[size_t(cy)] * cols[size_t(cx)]);
      out[i] = area > 0 ? float(count[i]) / area : 0.f;
    }
  }
  return out;
}

std::vector<float> Luminance(const Image& img, int out_w, int out_h) {
  const int c = img.channels;
  return BoxAverage(img, out_w, out_h, [c](const uint8_t* p) {
    if (c == 1) return p[0] / 255.f;
    return (0.299f * p[0] + 0.587f * p[1] + 0.114f * p[2]) / 255.f;
  });
}

std::vector<float> Blur(const std::vector<float>& g, int w, int h, float sigma) {
  if (sigma <= 0) return g;
  const int r = std::max(1, int(std::ceil(2.5f * sigma)));
  std::vector<float> k(2 * r + 1);
  float ks = 0;
  for (int i = -r; i <= r; ++i) ks += k[i + r] = std::exp(-0.5f * i * i / (sigma * sigma));
  for (float& v : k) v /= ks;
  std::vector<float> tmp(g.size()), out(g.size());
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      float s = 0;
      for (int i = -r; i <= r; ++i) s += k[i + r] * g[size_t(y) * w + std::clamp(x + i, 0, w - 1)];
      tmp[size_t(y) * w + x] = s;
    }
  }
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      float s = 0;
      for (int i = -r; i <= r; ++i)
        s += k[i + r] * tmp[size_t(std::clamp(y + i, 0, h - 1)) * w + x];
      out[size_t(y) * w + x] = s;
    }
  }
  return out;
}

std::vector<uint8_t> Thin(std::vector<uint8_t> img, int w, int h) {
  auto at = [&](int x, int y) -> int {
    return (x < 0 || y < 0 || x >= w || y >= h) ? 0 : img[size_t(y) * w + x];
  };
  std::vector<size_t> remove;
  for (bool changed = true; changed;) {
    changed = false;
    for (int pass = 0; pass < 2; ++pass) {
      remove.clear();
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          if (!at(x, y)) continue;
          // Neighbours p2..p9 clockwise from north.
          const int p[8] = {at(x, y - 1), at(x + 1, y - 1), at(x + 1, y), at(x + 1, y + 1),
                            at(x, y + 1), at(x - 1, y + 1), at(x - 1, y), at(x - 1, y - 1)};
          int b = 0, a = 0;
          for (int i = 0; i < 8; ++i) {
            b += p[i];
            a += (!p[i] && p[(i + 1) % 8]);
          }
          if (b < 2 || b > 6 || a != 1) continue;
          const bool c1 = pass == 0 ? !(p[0] && p[2] && p[4]) : !(p[0] && p[2] && p[6]);
          const bool c2 = pass == 0 ? !(p[2] && p[4] && p[6]) : !(p[0] && p[4] && p[6]);
          if (c1 && c2) remove.push_back(size_t(y) * w + x);
        }
      }
      for (size_t i : remove) img[i] = 0;
      changed |= !remove.empty();
    }
  }
  return img;
}

void CenterAndNormalize(std::vector<float>* v, size_t begin, size_t end) {
  if (end <= begin) return;
  double mean = 0;
  for (size_t i = begin; i < end; ++i) mean += (*v)[i];
  mean /= double(end - begin);
  double norm = 0;
  for (size_t i = begin; i < end; ++i) {
    (*v)[i] -= float(mean);
    norm += double((*v)[i]) * (*v)[i];
  }
  const float inv = norm > 1e-20 ? float(1.0 / std::sqrt(norm)) : 0.f;
  for (size_t i = begin; i < end; ++i) (*v)[i] *= inv;
}

}  // namespace vicx::encoders
