// MP4 video files from RGB frames (OpenCV's FFmpeg backend, MPEG-4 Part 2 'mp4v').
//
// Used for human-facing outputs (demos, evaluation videos), never for data: datasets keep
// lossless PNG frames.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "core/image.h"

namespace vicx {

// Writes `frames` (all the same size, RGB) to `path` atomically.
absl::Status WriteMp4Atomic(const std::string& path, const std::vector<Image>& frames, double fps);

// Tiles `images` (same size, RGB) into rows of `per_row`, padding the last row with black.
Image TileImages(const std::vector<const Image*>& images, int per_row);

}  // namespace vicx
