// Images <-> wire frames (vicx.v1.Frame), for the server, the clients and vicx-videogen.
//
// Decoding checks every field.
//
// Errors are INVALID_ARGUMENT naming the field and the frame index ("frames[3].data: not a PNG
// file"), so a caller can find the bad frame in a long video. All frames of a video must have
// the first frame's size.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/image/image.h"
#include "google/protobuf/repeated_ptr_field.h"
#include "vicx/v1/frames.pb.h"

namespace vicx {

struct FrameLimits {
  int max_frames = 512;
  int max_side = 1024;  // pixels, width and height
};

// `field` names the repeated field in errors ("frames"). A server decodes a request's frames
// one at a time instead (a whole request decoded at once can take gigabytes): CheckFrameCount,
// then DecodeFrameOf for each, which is what DecodeFrames does.

// At least one frame, at most limits.max_frames.
absl::Status CheckFrameCount(int count, const FrameLimits& limits,
                             const std::string& field = "frames");

absl::StatusOr<std::vector<Image>> DecodeFrames(
    const google::protobuf::RepeatedPtrField<vicx::v1::Frame>& frames, const FrameLimits& limits,
    const std::string& field = "frames");

absl::StatusOr<Image> DecodeFrame(const vicx::v1::Frame& frame, int max_side,
                                  const std::string& field);

// field[index] decoded; it must have the size of field[0], `first` (one resolution a video).
absl::StatusOr<Image> DecodeFrameOf(const vicx::v1::Frame& frame, int index, ImageSize first,
                                    int max_side, const std::string& field = "frames");

// field[index]'s mask (Frame.mask, which must be set) decoded: a one-channel PNG of the frame's
// size, which must be field[0]'s, `first`. The frame is checked as DecodeFrameOf checks it
// (header, declared and video size), not decoded: a model that reads masks reads only these.
absl::StatusOr<Image> DecodeMaskOf(const vicx::v1::Frame& frame, int index, ImageSize first,
                                   int max_side, const std::string& field = "frames");

// A frame's size from its header (PNG, JPEG) or its fields (RAW_RGB8), with every check
// DecodeFrame makes before decoding (encoding, signature, the side limit, the declared size):
// what the frame will cost, before anything is decoded.
absl::StatusOr<ImageSize> FrameSize(const vicx::v1::Frame& frame, int max_side,
                                    const std::string& field);

// PNG (lossless, compact for arm-only frames) or raw RGB8. Fails only on an empty image or a
// PNG encoder error.
absl::StatusOr<vicx::v1::Frame> EncodeFrame(const Image& image, vicx::v1::ImageEncoding encoding);

// Appends every image to `out` (a request's frames); errors name the frame ("frames[3]: ...").
// `masks`, when given, holds one 1-channel robot mask per image, sent as each frame's mask.
absl::Status EncodeFrames(const std::vector<Image>& images, vicx::v1::ImageEncoding encoding,
                          google::protobuf::RepeatedPtrField<vicx::v1::Frame>* out,
                          const std::vector<Image>* masks = nullptr);

}  // namespace vicx
