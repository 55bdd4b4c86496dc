// The gripper head: V2T-ICON's gripper opening read from a crop of the frame around the hand.
//
// Why a second stage: the network sees each frame as one token, a projection of the whole
// encoded image, and at 224 px the fingers' opening is a few pixels that move with the hand:
// it does not show in that token (held-out tasks that keep the gripper closed are read as open,
// 0.6 mean abs error). Here the translated hand position is projected into the fixed camera the
// model was trained for, the fingertips are found in the arm mask just below that point (the
// lowest arm pixels in a small search window: the fingers hang below the hand), and the opening
// is a linear function (ridge regression, fitted by `vicx fit-gripper`) of the arm mask in a
// small crop aligned on them. The mask, not the colours, so that it reads any arm colour and
// survives the lighting and colour shifts of generated videos.
//
// Everything is plain data in the model's calibration (calibration.json "gripper_head",
// optional; the weights in its safetensors file): the camera matrix and frame size, the crop
// geometry, the weights. Without a head the network's opening is used.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "core/image/camera.h"
#include "core/image/image.h"

namespace vicx::calib {

// Bound of every geometry field (pixels): far beyond a hand's size at any sane resolution.
inline constexpr int kMaxHeadGeometry = 256;

struct GripperHead {
  bool enabled = false;
  int image_width = 0, image_height = 0;  // the frames `camera` projects into
  CameraMatrix camera{};
  // Geometry in pixels of image_width x image_height frames (others are sampled to that size);
  // the defaults suit 224 px frames, where the hand is about 20 px tall.
  int search_half_width = 16;     // columns either side of the projected hand
  int search_above = 8;           // rows above it ...
  int search_below = 48;          // ... and below it (rows grow downwards in the frames)
  int crop_width = 20;            // the aligned crop: centred on the fingertips' column ...
  int crop_height = 20;           // ... and ending at their lowest row
  int foreground_threshold = 24;  // a pixel is arm when its largest channel exceeds this
  std::vector<float> weights;     // crop_height * crop_width, row-major over the crop
  double bias = 0;
  std::string calibration;  // how it was fitted, for people (free text)
};

// Sizes and geometry within sane ranges and weights of the crop's size, when enabled.
absl::Status ValidateGripperHead(const GripperHead& head);

// Where the fingertips of a hand at about `hand` (metres) are in an arm-only frame, in the head's
// pixels: (column, row) of the lowest arm row in the search window around the projected hand and
// the arm's centre column over the few rows above it. nullopt when the hand projects off the frame
// or no arm pixel is near it. The head's crop is aligned on this point.
std::optional<std::array<double, 2>> FindFingertips(const GripperHead& head, const Image& arm_only,
                                                    const std::array<double, 3>& hand);

// The crop the head reads (crop_height * crop_width values, 1 arm, 0 not) of an arm-only frame
// (robot on black) whose hand is at `hand` (metres); nullopt when the hand projects off the frame
// or no arm pixel is near it.
std::optional<std::vector<float>> GripperCrop(const GripperHead& head, const Image& arm_only,
                                              const std::array<double, 3>& hand);

// The opening (0 closed .. 1 open) a crop of the head's size reads: bias + weights . crop,
// clamped.
double GripperOpeningOfCrop(const GripperHead& head, const std::vector<float>& crop);

// GripperCrop, then GripperOpeningOfCrop; nullopt as GripperCrop (or for a head whose weights do
// not fit its crop, which ValidateGripperHead refuses).
std::optional<double> ReadGripperOpening(const GripperHead& head, const Image& arm_only,
                                         const std::array<double, 3>& hand);

}  // namespace vicx::calib
