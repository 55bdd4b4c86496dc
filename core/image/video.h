// MP4 video files from RGB frames (OpenCV's FFmpeg backend, MPEG-4 Part 2 'mp4v').
//
// Used for human-facing outputs (demos, evaluation videos), never for data: datasets keep
// lossless PNG frames. Frames are streamed to the encoder, so a long video never sits in
// memory, and the file appears under its final name only when Close() succeeds.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/image/image.h"

namespace vicx {

class Mp4Writer {
 public:
  static absl::StatusOr<std::unique_ptr<Mp4Writer>> Open(const std::string& path, int width,
                                                         int height, double fps);
  ~Mp4Writer();  // an unclosed writer removes its temporary file
  absl::Status Write(const Image& frame);
  absl::Status Close();

 private:
  Mp4Writer() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The frames of a video for translation: an MP4 (or any container FFmpeg reads) file, a
// directory of PNG/JPEG frames (file names sorted), or a dataset episode directory (its arm/
// frames). Fails on more than `max_frames` frames, on frames of different sizes, and on a
// directory without frames; errors name the file.
absl::StatusOr<std::vector<Image>> ReadVideoFrames(const std::string& path, int max_frames);

// Tiles `images` (same size, RGB) into rows of `per_row`, padding the last row with black.
Image TileImages(const std::vector<const Image*>& images, int per_row);

}  // namespace vicx
