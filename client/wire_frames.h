// Images <-> wire frames (vicx.v1.Frame) on the client side.
#pragma once

#include "absl/status/statusor.h"
#include "core/image.h"
#include "vicx/v1/frames.pb.h"

namespace vicx {

// PNG (lossless, compact for arm-only frames) or raw RGB8. Fails only on an empty image or a
// PNG encoder error.
absl::StatusOr<vicx::v1::Frame> EncodeFrame(const Image& image, vicx::v1::ImageEncoding encoding);

}  // namespace vicx
