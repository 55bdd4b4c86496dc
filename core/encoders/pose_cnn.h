// "pose-cnn": a small learned CNN over the robot mask, trained so that frames of the same robot
// state in differently built arms map close together and different states far apart.
//
// The hand-built silhouette encodes where an arm's pixels are, so a thicker or boxier arm in the
// same pose looks like another pose. This network is trained (client/model/train_encoder, with
// LibTorch) on exact cross-arm pairs: one rollout rendered in several arms of the embodiment
// family. Once trained it is frozen like any encoder here, and this file runs it without
// LibTorch. It reads only the mask, so colour, texture and lighting cannot move it.
//
// The network, on the mask's coverage over a 64 x 64 grid (values in [0, 1], zero padding):
//   conv1 3x3 stride 2, 1 -> 16, ReLU      (32 x 32)
//   conv2 3x3 stride 2, 16 -> 32, ReLU     (16 x 16)
//   conv3 3x3 stride 1, 32 -> 32, ReLU     (16 x 16: the trunk)
//   patch 1x1 on the trunk, 32 -> 8        (16 x 16 x 8: the patch grid V2T-ICON reads)
//   embed 1x1 on the trunk, 32 -> 1        (16 x 16, flattened row-major and L2-normalised:
//                                           the 256-D global feature retrieval compares)
// Both heads are convolutions, so the global feature is a map of where pose-bearing parts
// are, computed the same way everywhere in the frame: a fully connected head would learn the
// poses of its training rollouts and fall apart on the others (measured so on family
// validation arms: 19 mm top-5 median on canonical, against the silhouette's 9).
// Weights are one safetensors file ("<layer>.weight" in torch's layouts and "<layer>.bias");
// its sha256 is the encoder's identity, so stores and models built with other weights are
// refused. The file is found by name on the encoder search path (LearnedEncoderDirs).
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
inline constexpr int kPoseCnnInput = 64;
inline constexpr int kPoseCnnGrid = 16;
inline constexpr int kPoseCnnPatchDim = 8;
inline constexpr int kPoseCnnGlobalDim = kPoseCnnGrid * kPoseCnnGrid;

struct PoseCnnConv {
  const char* name;
  int in, out, kernel, stride;  // padding is kernel / 2
  bool relu;
};
inline constexpr PoseCnnConv kPoseCnnTrunk[] = {
    {"conv1", 1, 16, 3, 2, true},
    {"conv2", 16, 32, 3, 2, true},
    {"conv3", 32, 32, 3, 1, true},
};
inline constexpr PoseCnnConv kPoseCnnPatchHead = {"patch", 32, kPoseCnnPatchDim, 1, 1, false};
inline constexpr PoseCnnConv kPoseCnnEmbedHead = {"embed", 32, 1, 1, 1, false};

// The network's input: the robot mask's coverage of each cell of a 64 x 64 grid, row-major.
// A mask (1 channel, 255 robot) or an arm-only frame (its non-black pixels) reads the same way.
std::vector<float> PoseCnnInput(const Image& mask);

// Loads and checks the weights file (every tensor present with its shape, no others).
absl::StatusOr<std::unique_ptr<ImageEncoder>> MakePoseCnnEncoder(const std::string& weights_path);

// Where learned encoders' weights are looked for: each directory of VICX_ENCODER_PATH
// (colon-separated), then "models" (relative to the working directory, as the server's
// default model is). An encoder named N is the file D/N/encoder.safetensors.
std::vector<std::string> LearnedEncoderDirs();

// The first weights file of encoder `name` on the search path whose sha256 is `sha256` (any,
// when empty); the error lists the places searched.
absl::StatusOr<std::string> FindLearnedEncoder(const std::string& name, const std::string& sha256);

}  // namespace vicx
