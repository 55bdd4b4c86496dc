// Wire frames (vicx.v1.Frame) -> RGB images, with every field checked.
//
// Errors are INVALID_ARGUMENT naming the field and the frame index ("frames[3].data: not a PNG
// file"), so a caller can find the bad frame in a long video. All frames of a video must have
// the first frame's size.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/image.h"
#include "google/protobuf/repeated_ptr_field.h"
#include "vicx/v1/frames.pb.h"

namespace vicx::server {

struct FrameLimits {
  int max_frames = 512;
  int max_side = 1024;  // pixels, width and height
};

// `field` names the repeated field in errors ("frames").
absl::StatusOr<std::vector<Image>> DecodeFrames(
    const google::protobuf::RepeatedPtrField<vicx::v1::Frame>& frames, const FrameLimits& limits,
    const std::string& field = "frames");

absl::StatusOr<Image> DecodeFrame(const vicx::v1::Frame& frame, int max_side,
                                  const std::string& field);

}  // namespace vicx::server
