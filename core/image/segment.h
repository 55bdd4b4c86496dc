// Full-scene frames -> arm-only frames (robot pixels kept, everything else black).
//
// V2T-ICON reads arm-only images. Our renderer produces them from MuJoCo's segmentation pass,
// but a video model's output is a full scene, so the server (and the client) can segment it:
//   background  pixels that differ from a frame of the same scene without the robot (the
//               empty scene render, or a clean plate) by more than a threshold are robot;
//   colour key  pixels whose hue is close to one of the robot's colours (and saturated and
//               bright enough for hue to mean something) are robot.
// Both clean the mask with a small morphological opening, so isolated pixels are dropped.
// Classical and cheap (well under a millisecond a frame at 224 x 224); a learned segmenter
// would be the step up for real videos.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/image/image.h"

namespace vicx {

struct BackgroundSegmentation {
  Image background;    // RGB, the frames' size
  int threshold = 30;  // max over channels of |frame - background| that still counts as scene
};

struct ColorKeySegmentation {
  std::vector<std::array<uint8_t, 3>> colors;  // RGB of the robot's parts
  int hue_tolerance = 10;                      // degrees / 2, as OpenCV's 0..180 hue scale
  int min_saturation = 60;                     // 0..255
  int min_value = 30;                          // 0..255 (dark pixels have no reliable hue)
};

// Errors (InvalidArgument) name what is wrong: sizes that differ, non-RGB input, no colours.
absl::StatusOr<Image> SegmentByBackground(const Image& frame, const BackgroundSegmentation& s);
absl::StatusOr<Image> SegmentByColorKey(const Image& frame, const ColorKeySegmentation& s);
// The robot masks the two find (1 channel, 255 robot, 0 elsewhere), for models that read masks:
// a robot pixel as dark as the black background is robot here and lost in the arm-only frame.
absl::StatusOr<Image> MaskByBackground(const Image& frame, const BackgroundSegmentation& s);
absl::StatusOr<Image> MaskByColorKey(const Image& frame, const ColorKeySegmentation& s);
// The arm-only frame a robot mask (1 channel, the frame's size, robot above 0) cuts out of
// `frame`, however the mask was found (a renderer, a learned segmenter).
absl::StatusOr<Image> ArmOnlyUnderMask(const Image& frame, const Image& mask);

}  // namespace vicx
