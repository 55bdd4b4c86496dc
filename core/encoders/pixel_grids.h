// Shared pixel helpers of the encoders: the robot mask of an arm-only frame, box resampling.
#pragma once

#include <cstdint>
#include <vector>

#include "core/image/image.h"

namespace vicx::encoders {

// Robot pixels of an arm-only frame are the non-black ones (the background is exactly 0; a
// threshold tolerates codec noise in frames that went through JPEG or video).
inline constexpr int kMaskThreshold = 24;

// Fraction of robot pixels in each cell of an out_w x out_h grid over the frame.
std::vector<float> MaskCoverage(const Image& arm_only, int out_w, int out_h);

// Luminance in [0, 1] of each cell of an out_w x out_h grid (box average).
std::vector<float> Luminance(const Image& arm_only, int out_w, int out_h);

// Separable Gaussian blur of a w x h grid, clamped borders.
std::vector<float> Blur(const std::vector<float>& g, int w, int h, float sigma);

// Zhang-Suen thinning of a binary w x h grid (values 0 or 1): the one-pixel-wide centre lines
// of the shapes, independent of how thick the shapes are.
std::vector<uint8_t> Thin(std::vector<uint8_t> img, int w, int h);

// Subtracts the mean and scales to unit L2 norm (all-zero input stays zero).
void CenterAndNormalize(std::vector<float>* v, size_t begin, size_t end);

}  // namespace vicx::encoders
