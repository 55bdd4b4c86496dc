#include "client/wire_frames.h"

#include "absl/strings/str_cat.h"

namespace vicx {

absl::StatusOr<vicx::v1::Frame> EncodeFrame(const Image& image, vicx::v1::ImageEncoding encoding) {
  if (image.empty() || image.channels != 3) {
    return absl::InvalidArgumentError("frame: an RGB image is required");
  }
  vicx::v1::Frame f;
  f.set_width(uint32_t(image.width));
  f.set_height(uint32_t(image.height));
  f.set_encoding(encoding);
  switch (encoding) {
    case vicx::v1::IMAGE_ENCODING_PNG: {
      auto png = EncodePng(image, 1);
      if (!png.ok()) return png.status();
      f.set_data(std::move(*png));
      return f;
    }
    case vicx::v1::IMAGE_ENCODING_RAW_RGB8:
      f.set_data(std::string(image.pixels.begin(), image.pixels.end()));
      return f;
    default:
      return absl::InvalidArgumentError(absl::StrCat(
          "encoding: ", int(encoding), " is not one the client writes (PNG, RAW_RGB8)"));
  }
}

}  // namespace vicx
