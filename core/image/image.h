// Plain RGB8 / mask images and their PNG encoding.
//
// Images cross every module boundary (renderer -> dataset -> encoder -> server), so they are a
// plain struct: row-major, top row first, tightly packed RGB. PNG is the lossless file format of
// datasets; decoding reports malformed or oversized input as an error status.
#pragma once

#include <cstdint>
#include <string>
#include <vector>
#include "absl/strings/string_view.h"

#include "absl/status/statusor.h"

namespace vicx {

struct Image {
  int width = 0;
  int height = 0;
  int channels = 3;             // 3: RGB8, 1: 8-bit gray / mask (0 or 255)
  std::vector<uint8_t> pixels;  // width * height * channels bytes, top row first

  Image() = default;
  Image(int w, int h, int c) : width(w), height(h), channels(c), pixels(size_t(w) * h * c, 0) {}
  bool empty() const { return pixels.empty(); }
  uint8_t* row(int y) { return pixels.data() + size_t(y) * width * channels; }
  const uint8_t* row(int y) const { return pixels.data() + size_t(y) * width * channels; }
};

// Largest side we accept when decoding outside input (bounds memory per frame).
inline constexpr int kMaxImageSide = 8192;

absl::StatusOr<std::string> EncodePng(const Image& img, int compression = 3);

// PNG or JPEG. The size in the file's header is checked against `max_side` before anything is
// decoded: a few kilobytes of compressed zeros can otherwise claim gigabytes of pixels.
absl::StatusOr<Image> DecodePng(absl::string_view bytes, int max_side = kMaxImageSide);

// Width and height from a PNG (IHDR) or JPEG (first SOFn) header, without decoding pixels.
struct ImageSize {
  int width = 0;
  int height = 0;
};
absl::StatusOr<ImageSize> PeekImageSize(absl::string_view bytes);
absl::StatusOr<Image> ReadPng(const std::string& path);
absl::Status WritePngAtomic(const std::string& path, const Image& img, int compression = 3);

// The size `size` takes scaled down (aspect kept, rounded, at least 1) so that neither side
// exceeds `max_side`; unchanged when it fits.
ImageSize FitWithin(ImageSize size, int max_side);
// `img` at FitWithin's size, each pixel the mean of those it covers (area averaging), or as it is
// when it fits: what a server keeps of a frame larger than the translator reads.
absl::StatusOr<Image> ShrinkToFit(Image img, int max_side);

// `img` (RGB or 1 channel) at width x height, aspect not kept: area averaging where a side
// shrinks, bilinear where it grows; a copy when the size is already that.
absl::StatusOr<Image> ResizeImage(const Image& img, int width, int height);

// Grows (radius > 0) or shrinks (radius < 0) the non-black pixels of an arm-only frame by
// |radius| pixels (elliptical kernel). Training augments with it so that a model learns poses
// rather than one arm's link thickness.
absl::StatusOr<Image> MorphArm(const Image& arm_only, int radius);

}  // namespace vicx
