#include "proto/frame_codec.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "core/base/status_macros.h"

namespace vicx {
namespace {

using vicx::v1::Frame;
using vicx::v1::ImageEncoding;

bool HasPngSignature(absl::string_view b) {
  return b.size() >= 8 && b.substr(0, 8) == absl::string_view("\x89PNG\r\n\x1a\n", 8);
}
bool HasJpegSignature(absl::string_view b) {
  return b.size() >= 3 && static_cast<unsigned char>(b[0]) == 0xFF &&
         static_cast<unsigned char>(b[1]) == 0xD8 && static_cast<unsigned char>(b[2]) == 0xFF;
}

absl::Status Invalid(const std::string& field, absl::string_view why) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", why));
}

// One resolution a video: `name` (field[i]) must have field[0]'s size.
absl::Status CheckSameSize(ImageSize size, ImageSize first, const std::string& name,
                           const std::string& field) {
  if (size.width == first.width && size.height == first.height) return absl::OkStatus();
  return Invalid(name, absl::StrCat("is ", size.width, "x", size.height, " but ", field, "[0] is ",
                                    first.width, "x", first.height, " (mixed resolutions)"));
}

absl::Status TooLarge(const std::string& field, int width, int height, int max_side) {
  return Invalid(field, absl::StrCat(width, "x", height, " is larger than the server's limit of ",
                                     max_side, " pixels a side"));
}

}  // namespace

absl::StatusOr<ImageSize> FrameSize(const Frame& frame, int max_side, const std::string& field) {
  const absl::string_view data = frame.data();
  if (data.empty()) return Invalid(field + ".data", "empty");
  if (frame.width() > uint32_t(max_side) || frame.height() > uint32_t(max_side)) {
    return TooLarge(field, int(std::min<uint32_t>(frame.width(), 1u << 30)),
                    int(std::min<uint32_t>(frame.height(), 1u << 30)), max_side);
  }
  switch (frame.encoding()) {
    case vicx::v1::IMAGE_ENCODING_PNG:
    case vicx::v1::IMAGE_ENCODING_JPEG: {
      const bool png = frame.encoding() == vicx::v1::IMAGE_ENCODING_PNG;
      if (png ? !HasPngSignature(data) : !HasJpegSignature(data)) {
        return Invalid(field + ".data", png ? "not a PNG file (encoding says PNG)"
                                            : "not a JPEG file (encoding says JPEG)");
      }
      // The header's size is checked before decoding: the pixels of a small file can be huge.
      auto size = PeekImageSize(data);
      if (!size.ok()) return Invalid(field + ".data", size.status().message());
      if (size->width > max_side || size->height > max_side) {
        return TooLarge(field, size->width, size->height, max_side);
      }
      if ((frame.width() != 0 && int(frame.width()) != size->width) ||
          (frame.height() != 0 && int(frame.height()) != size->height)) {
        return Invalid(field, absl::StrCat("width/height say ", frame.width(), "x", frame.height(),
                                           " but the image is ", size->width, "x", size->height));
      }
      return *size;
    }
    case vicx::v1::IMAGE_ENCODING_RAW_RGB8: {
      if (frame.width() == 0 || frame.height() == 0) {
        return Invalid(field, "width and height are required for RAW_RGB8");
      }
      const size_t want = size_t(frame.width()) * frame.height() * 3;
      if (data.size() != want) {
        return Invalid(field + ".data", absl::StrCat(data.size(), " bytes, but ", frame.width(),
                                                     "x", frame.height(), " RGB8 is ", want));
      }
      return ImageSize{int(frame.width()), int(frame.height())};
    }
    case vicx::v1::IMAGE_ENCODING_UNSPECIFIED:
      return Invalid(field + ".encoding", "unspecified (PNG, JPEG or RAW_RGB8)");
    default:
      return Invalid(field + ".encoding", absl::StrCat("unknown value ", int(frame.encoding())));
  }
}

absl::StatusOr<Image> DecodeFrame(const Frame& frame, int max_side, const std::string& field) {
  VICX_ASSIGN_OR_RETURN(const ImageSize size, FrameSize(frame, max_side, field));
  Image img;
  if (frame.encoding() == vicx::v1::IMAGE_ENCODING_RAW_RGB8) {
    img = Image(size.width, size.height, 3);
    std::copy(frame.data().begin(), frame.data().end(), img.pixels.begin());
    return img;
  }
  auto decoded = DecodePng(frame.data(), max_side);
  if (!decoded.ok()) return Invalid(field + ".data", decoded.status().message());
  img = std::move(*decoded);
  if (img.width != size.width || img.height != size.height) {
    return Invalid(field, absl::StrCat("the image decodes to ", img.width, "x", img.height,
                                       " but its header says ", size.width, "x", size.height));
  }
  if (img.channels != 3) {
    return Invalid(field + ".data", absl::StrCat("has ", img.channels, " channels, RGB wanted"));
  }
  return img;
}

absl::StatusOr<Image> DecodeMaskOf(const Frame& frame, int index, ImageSize first, int max_side,
                                   const std::string& field) {
  const std::string frame_name = absl::StrCat(field, "[", index, "]");
  VICX_ASSIGN_OR_RETURN(const ImageSize size, FrameSize(frame, max_side, frame_name));
  VICX_RETURN_IF_ERROR(CheckSameSize(size, first, frame_name, field));
  const std::string name = frame_name + ".mask";
  auto decoded = DecodePng(frame.mask(), max_side);
  if (!decoded.ok()) return Invalid(name, decoded.status().message());
  if (decoded->channels != 1) {
    return Invalid(name, absl::StrCat("has ", decoded->channels, " channels, one wanted"));
  }
  if (decoded->width != size.width || decoded->height != size.height) {
    return Invalid(name, absl::StrCat("is ", decoded->width, "x", decoded->height,
                                      " but its frame is ", size.width, "x", size.height));
  }
  return decoded;
}

absl::Status CheckFrameCount(int count, const FrameLimits& limits, const std::string& field) {
  if (count <= 0) return Invalid(field, "the video has no frames");
  if (count > limits.max_frames) {
    return Invalid(field, absl::StrCat(count, " frames, the server takes at most ",
                                       limits.max_frames, " per request"));
  }
  return absl::OkStatus();
}

absl::StatusOr<Image> DecodeFrameOf(const Frame& frame, int index, ImageSize first, int max_side,
                                    const std::string& field) {
  const std::string name = absl::StrCat(field, "[", index, "]");
  VICX_ASSIGN_OR_RETURN(Image img, DecodeFrame(frame, max_side, name));
  VICX_RETURN_IF_ERROR(CheckSameSize({img.width, img.height}, first, name, field));
  return img;
}

absl::StatusOr<std::vector<Image>> DecodeFrames(
    const google::protobuf::RepeatedPtrField<Frame>& frames, const FrameLimits& limits,
    const std::string& field) {
  VICX_RETURN_IF_ERROR(CheckFrameCount(frames.size(), limits, field));
  VICX_ASSIGN_OR_RETURN(const ImageSize first,
                        FrameSize(frames[0], limits.max_side, absl::StrCat(field, "[0]")));
  std::vector<Image> out;
  out.reserve(size_t(frames.size()));
  for (int i = 0; i < frames.size(); ++i) {
    VICX_ASSIGN_OR_RETURN(Image img, DecodeFrameOf(frames[i], i, first, limits.max_side, field));
    out.push_back(std::move(img));
  }
  return out;
}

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

absl::Status EncodeFrames(const std::vector<Image>& images, vicx::v1::ImageEncoding encoding,
                          google::protobuf::RepeatedPtrField<vicx::v1::Frame>* out,
                          const std::vector<Image>* masks) {
  if (masks && masks->size() != images.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("masks: ", masks->size(), " for ", images.size(), " frames"));
  }
  for (size_t i = 0; i < images.size(); ++i) {
    auto f = EncodeFrame(images[i], encoding);
    if (!f.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("frames[", i, "]: ", f.status().message()));
    }
    if (masks) {
      const Image& m = (*masks)[i];
      if (m.channels != 1 || m.width != images[i].width || m.height != images[i].height) {
        return absl::InvalidArgumentError(
            absl::StrCat("frames[", i, "].mask: one channel of the frame's size wanted"));
      }
      auto png = EncodePng(m, 1);
      if (!png.ok()) return png.status();
      f->set_mask(std::move(*png));
    }
    *out->Add() = std::move(*f);
  }
  return absl::OkStatus();
}

}  // namespace vicx
