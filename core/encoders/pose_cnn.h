// "pose-cnn": a small learned CNN that redraws any arm's robot mask as the canonical arm's
// silhouette in the same pose, then encodes that silhouette as the "silhouette" encoder does.
//
// The hand-built silhouette encodes where an arm's pixels are, so a thicker or boxier arm in the
// same pose looks like another pose. This network is trained (client/model/train_encoder, with
// LibTorch) on exact cross-arm pairs: one rollout rendered in several arms of the embodiment
// family, where the canonical arm's frame of the same step is the target. Frames of one state
// in any arm therefore map to one feature, and different states stay as far apart as the
// silhouette puts them, a metric known to follow the robot's pose. Once trained the network is
// frozen like any encoder here, and this file runs it without LibTorch. It reads only the mask,
// so colour, texture and lighting cannot move it.
//
// The network, on the mask's coverage over a 64 x 64 grid (values in [0, 1], zero padding):
//   conv1 3x3 stride 2, 1 -> 16, ReLU      (32 x 32)
//   conv2 3x3 stride 2, 16 -> 32, ReLU     (16 x 16)
//   conv3 3x3 stride 1, 32 -> 32, ReLU     (16 x 16)
//   nearest-neighbour upsampling x2        (32 x 32)
//   conv4 3x3 stride 1, 32 -> 8, ReLU      (32 x 32)
//   head  1x1, 8 -> 1, sigmoid             (32 x 32: the canonical arm's silhouette coverage)
// The features are the silhouette's, computed from that coverage: patches are the 2 x 2
// sub-cells of each cell of a 16 x 16 grid (4-D), the global feature the 16 x 16 coverage
// blurred by one cell, centred and L2-normalised (256-D).
//
// Weights are one safetensors file ("<layer>.weight" in torch's layout and "<layer>.bias"); its
// sha256 is the encoder's identity, so stores and models built with other weights are refused.
// The file is found by name on the encoder search path (LearnedEncoderDirs).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/encoders/encoder.h"
#include "core/image/image.h"

namespace vicx {

inline constexpr char kPoseCnnName[] = "pose-cnn";
inline constexpr char kPoseCnnFormat[] = "vicx-pose-cnn";
inline constexpr int kPoseCnnInput = 64;   // input grid side
inline constexpr int kPoseCnnOutput = 32;  // output (silhouette fine grid) side
inline constexpr int kPoseCnnGrid = 16;    // feature grid side

struct PoseCnnConv {
  const char* name;
  int in, out, kernel, stride;  // padding is kernel / 2
};
// Before the upsampling, each followed by ReLU.
inline constexpr PoseCnnConv kPoseCnnDown[] = {
    {"conv1", 1, 16, 3, 2},
    {"conv2", 16, 32, 3, 2},
    {"conv3", 32, 32, 3, 1},
};
inline constexpr PoseCnnConv kPoseCnnUp = {"conv4", 32, 8, 3, 1};  // after it, ReLU
inline constexpr PoseCnnConv kPoseCnnHead = {"head", 8, 1, 1, 1};  // then sigmoid

// The network's input: the robot mask's coverage of each cell of a 64 x 64 grid, row-major.
// A mask (1 channel, 255 robot) or an arm-only frame (its non-black pixels) reads the same way.
std::vector<float> PoseCnnInput(const Image& mask);

// What the network is trained to output for the canonical arm's frame: its arm-only frame's
// coverage (non-black pixels, as the "silhouette" encoder counts them) on the 32 x 32 grid.
std::vector<float> PoseCnnTarget(const Image& canonical_arm_only);

// The silhouette features of a 32 x 32 coverage grid (what Encode computes after the network).
void PoseCnnFeatures(const std::vector<float>& coverage, ImageFeatures* out);

// Loads and checks the weights file (every tensor present with its shape, no others).
absl::StatusOr<std::unique_ptr<ImageEncoder>> MakePoseCnnEncoder(const std::string& weights_path);
// The same from the file's bytes; errors name `weights_path`.
absl::StatusOr<std::unique_ptr<ImageEncoder>> PoseCnnEncoderFromBytes(
    const std::string& bytes, const std::string& weights_path);

// Where learned encoders' weights are looked for: each directory of VICX_ENCODER_PATH
// (colon-separated), then "models" (relative to the working directory, as the server's
// default model is). An encoder named N is the file D/N/encoder.safetensors.
std::vector<std::string> LearnedEncoderDirs();

// The first weights file of encoder `name` on the search path whose sha256 is `sha256` (any,
// when empty); the error lists the places searched.
absl::StatusOr<std::string> FindLearnedEncoder(const std::string& name, const std::string& sha256);

}  // namespace vicx
