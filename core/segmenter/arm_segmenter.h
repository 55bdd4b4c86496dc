// The learned arm segmenter: a full-scene RGB frame in, the robot's mask out.
//
// A video model draws the whole scene, and V2T-ICON reads only the arm (the paper cuts it out
// with SAM3). Background difference needs a robot-free view of the same scene and a colour key
// needs the robot's colours; this network needs neither. It is trained (client/model/
// train_segmenter, with LibTorch) on our simulator's renders, whose segmentation pass gives
// exact labels for free: every task scene, the embodiment family's arms with their colours,
// shapes, table and floor textures and lights, the generative profile's degradations, JPEG
// compression, and scale and crop jitter. Once trained it is frozen, and this file runs it
// without LibTorch, deterministically, on the packed convolutions of core/linalg.
//
// The network, a small U-Net on the frame resized to 224 x 224, values (v - 128) / 64:
//   enc1 3x3 stride 2, 3 -> 16, ReLU                     (112 x 112)
//   enc2 3x3 stride 2, 16 -> 32, ReLU                    (56 x 56)
//   enc3 3x3 stride 2, 32 -> 32, ReLU                    (28 x 28)
//   enc4 3x3 stride 1, 32 -> 32, ReLU                    (28 x 28)
//   dec2 3x3, [up2(enc4), enc2] 64 -> 16, ReLU           (56 x 56)
//   dec1 3x3, [up2(dec2), enc1] 32 -> 16, ReLU           (112 x 112)
//   head 1x1, 16 -> 1                                    (112 x 112 logits)
// (up2: nearest-neighbour upsampling x2; [a, b]: channels of a, then of b.) The logits are
// resized bilinearly to the frame's own size (torch's interpolate, align_corners = false), and
// a pixel is robot where its logit is above the segmenter's threshold: 0 (probability one
// half) unless its calibration.json, chosen on validation videos after training (`vicx
// calibrate-segmenter`), says otherwise.
//
// It is fully convolutional, so the trainer runs it on crops; frames of any size are resized to
// 224 x 224 first (aspect not kept: the network saw scale jitter, and the mask goes back to the
// frame's size).
//
// Weights are one safetensors file ("<layer>.weight" in torch's layout and "<layer>.bias") in
// the segmenter's directory, beside segmenter.json (how it was made); the file's sha256 is the
// segmenter's identity.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/image/image.h"

namespace vicx {

inline constexpr char kArmSegmenterFormat[] = "vicx-arm-segmenter";
inline constexpr char kArmSegmenterWeightsFile[] = "segmenter.safetensors";
inline constexpr char kArmSegmenterJson[] = "segmenter.json";
inline constexpr char kArmSegmenterCalibrationFile[] = "calibration.json";
inline constexpr char kArmSegmenterCalibrationFormat[] = "vicx-arm-segmenter-calibration";
inline constexpr int kArmSegmenterInput = 224;  // frames are resized to this square
inline constexpr double kArmSegmenterMaxThreshold = 20;

struct ArmSegmenterConv {
  const char* name;
  int in, out, kernel, stride;  // padding is kernel / 2
};
inline constexpr ArmSegmenterConv kArmSegmenterEncoder[] = {
    {"enc1", 3, 16, 3, 2},
    {"enc2", 16, 32, 3, 2},
    {"enc3", 32, 32, 3, 2},
    {"enc4", 32, 32, 3, 1},
};
inline constexpr ArmSegmenterConv kArmSegmenterDec2 = {"dec2", 64, 16, 3, 1};
inline constexpr ArmSegmenterConv kArmSegmenterDec1 = {"dec1", 32, 16, 3, 1};
inline constexpr ArmSegmenterConv kArmSegmenterHead = {"head", 16, 1, 1, 1};

// The network's input for an RGB image (any size the network's strides divide: a multiple of
// 8), pixel-major [h, w, 3], (v - 128) / 64: what the trainer feeds torch, channels first.
std::vector<float> ArmSegmenterInput(const Image& rgb);

// Bilinear resize (torch's interpolate, align_corners = false) of a [h, w] map to [oh, ow].
std::vector<float> ResizeLogits(const std::vector<float>& logits, int h, int w, int oh, int ow);

// Intersection over union of the robot pixels (above 24) of two masks of one size; 1 when
// neither has any, -1 when their sizes differ.
double MaskIoU(const Image& a, const Image& b);

// What is set after training, in DIR/calibration.json: {"format", "weights_sha256" (that of
// the weights beside it, else refused), "logit_threshold" (-20..20), "chosen_on" (how)}.
struct ArmSegmenterCalibration {
  double logit_threshold = 0;
  std::string chosen_on;
};
// The file's calibration; the default (threshold 0) when there is no file.
absl::StatusOr<ArmSegmenterCalibration> ReadArmSegmenterCalibration(
    const std::string& dir, const std::string& weights_sha256);
absl::Status WriteArmSegmenterCalibration(const std::string& dir, const std::string& weights_sha256,
                                          const ArmSegmenterCalibration& c);

class ArmSegmenter {
 public:
  // DIR/segmenter.safetensors, every tensor checked (present, shaped, finite, no others), and
  // DIR/calibration.json when there is one.
  static absl::StatusOr<std::unique_ptr<ArmSegmenter>> Load(const std::string& dir);
  // The same from the weights' bytes; errors name `source`.
  static absl::StatusOr<std::unique_ptr<ArmSegmenter>> FromBytes(const std::string& bytes,
                                                                 const std::string& source);
  ~ArmSegmenter();

  // The network's logits for an RGB image whose sides are multiples of 8, [h / 2, w / 2]
  // row-major (no resizing: what the parity test compares with LibTorch).
  absl::StatusOr<std::vector<float>> Logits(const Image& rgb) const;
  // The robot mask of an RGB frame of any size: 1 channel, the frame's size, 255 robot.
  absl::StatusOr<Image> Mask(const Image& rgb) const;

  // The weights file's sha256 (hex).
  const std::string& sha256() const { return sha256_; }
  double logit_threshold() const { return threshold_; }
  // For the calibration tool, which tries several.
  void set_logit_threshold(double t) { threshold_ = t; }

 private:
  struct Net;
  ArmSegmenter(std::unique_ptr<Net> net, std::string sha256);
  std::unique_ptr<Net> net_;
  std::string sha256_;
  double threshold_ = 0;
};

}  // namespace vicx
