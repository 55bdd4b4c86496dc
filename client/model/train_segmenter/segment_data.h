// The arm segmenter's data: full-scene frames with their exact robot masks (what `vicx collect`
// writes with --rgb and masks on), held in memory, and the augmented crops the trainer learns
// from.
//
// The renders already vary what a segmenter must ignore: every task scene with its objects,
// and the embodiment family's arm colours, shapes, table and floor textures and lights. The
// augmentation adds what a video model's output does to a frame: scale and crop jitter, a
// global lighting change, the generative degradation profile (colour and brightness of the
// robot, blur, noise, a small shift; client/loop/plan_degradation.h), and JPEG compression.
// Training data takes training arms only, validation data validation arms only
// (client/model/train/training_arms.h), checked per episode.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/loop/plan_degradation.h"
#include "core/base/rng.h"
#include "core/image/image.h"

namespace vicx::train {

struct SegmentFrame {
  std::string task, arm;
  Image rgb;   // the full scene
  Image mask;  // 1 channel, 255 robot
};

struct SegmentData {
  std::vector<SegmentFrame> frames;
  std::vector<std::string> tasks, arms;  // sorted, each once
};

enum class ArmRole { kTraining, kValidation };

// Every `frame_stride`-th frame of every episode of the datasets (each must have RGB frames and
// masks), read on `threads` threads; `flag` names the datasets in errors.
absl::StatusOr<SegmentData> LoadSegmentData(const std::vector<std::string>& dirs, int frame_stride,
                                            ArmRole role, int threads, const char* flag);

struct AugmentOptions {
  int crop = 128;                            // side of the square crops (a multiple of 8)
  double scale_min = 0.8, scale_max = 1.25;  // the frame is resized by this factor first
  // With this probability the robot's pixels and the rest get hue rotations of their own
  // (uniform over the circle) and saturation gains in [sat_min, sat_max]: the arm's colours,
  // and the scene's, then say nothing about which is which.
  double recolor_prob = 0.8;
  double sat_min = 0.6, sat_max = 1.4;
  double gray_prob = 0.05;   // share of crops turned grey (no hue at all)
  double light_gain = 0.2;   // whole-frame per-channel gain uniform in [1 - g, 1 + g]
  double light_offset = 20;  // whole-frame brightness offset uniform in [-o, o]
  double jpeg_prob = 0.5;    // share of crops JPEG-compressed, at quality jpeg_min..jpeg_max
  int jpeg_min = 30, jpeg_max = 95;
  DegradationProfile profile;  // the generative profile by default (set by the trainer)
};

// One training crop of `f`: scaled, cropped, recoloured, lit, degraded, compressed, with its
// mask.
void AugmentFrame(const SegmentFrame& f, const AugmentOptions& o, Rng* rng, Image* rgb,
                  Image* mask);

struct SegmentBatch {
  int n = 0, side = 0;
  std::vector<float> inputs;   // [n, 3, side, side] (ArmSegmenterInput, channels first)
  std::vector<float> targets;  // [n, 1, side, side], 1 robot
};

// `n` crops of uniformly drawn frames.
void SampleSegmentBatch(const SegmentData& data, int n, const AugmentOptions& o, Rng* rng,
                        SegmentBatch* out);

// `rgb` as the network's channels-first input.
std::vector<float> ChannelsFirstInput(const Image& rgb);

}  // namespace vicx::train
