// Small 2-D convolutions for CPU inference of the learned image networks (the pose encoder and
// the arm segmenter): im2col into one row per output pixel, then a linear layer on the packed
// kernels of kernels.h, with the weights reordered and packed once at load.
//
// Activation maps are pixel-major [h, w, c], so that one output pixel's receptive field is k
// rows of k * c contiguous floats and im2col copies whole runs. Weights come in torch's
// [out, in, k, k] layout (what the LibTorch trainers export), and padding is k / 2 zeros, as
// torch's Conv2d(padding = k / 2), so the same tensors give the same maps.
#pragma once

#include <vector>

#include "core/linalg/kernels.h"

namespace vicx::linalg {

struct Conv2dShape {
  int in = 0, out = 0, kernel = 3, stride = 1;
};

struct Conv2d {
  Conv2dShape shape;
  PackedLinear packed;  // [out, k * k * in], columns ordered (ky, kx, ci)
};

// `w` is [out, in, k, k] (torch's layout), `b` is [out].
Conv2d PackConv2d(const Conv2dShape& shape, const float* w, const float* b);

// One convolution of the [h, w, in] map `x` into `*y` ([oh, ow, out]), ReLU after it when
// `relu`. `cols` is scratch the caller may keep between calls.
void ApplyConv2d(const Conv2d& l, bool relu, const std::vector<float>& x, int h, int w,
                 std::vector<float>* y, int* oh, int* ow, std::vector<float>* cols);

// Nearest-neighbour upsampling x2 of the [h, w, c] map `x` (torch's interpolate, "nearest").
std::vector<float> Upsample2Nearest(const std::vector<float>& x, int h, int w, int c);

}  // namespace vicx::linalg
