#include "core/image/image.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "core/base/file_util.h"
#include "core/base/status_macros.h"

namespace vicx {
namespace {

// OpenCV reports errors by exception; none may escape this module.
template <typename F>
auto CatchCv(absl::string_view what, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": ", e.what()));
  }
}

uint32_t BigEndian(absl::string_view b, size_t at, int bytes) {
  uint32_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | static_cast<unsigned char>(b[at + size_t(i)]);
  return v;
}

// JPEG: markers from SOI to the first start-of-frame; every segment but the standalone markers
// carries a 2-byte length that includes itself.
absl::StatusOr<ImageSize> PeekJpegSize(absl::string_view b) {
  size_t at = 2;
  while (at + 1 < b.size()) {
    if (static_cast<unsigned char>(b[at]) != 0xFF) {
      return absl::InvalidArgumentError("JPEG: a marker was expected");
    }
    const unsigned char m = static_cast<unsigned char>(b[at + 1]);
    at += 2;
    if (m == 0xFF) {  // fill byte
      --at;
      continue;
    }
    if (m == 0x01 || (m >= 0xD0 && m <= 0xD8)) continue;  // standalone markers
    if (m == 0xD9 || m == 0xDA) break;                    // end of image / scan before a frame
    if (at + 2 > b.size()) break;
    const uint32_t len = BigEndian(b, at, 2);
    if (len < 2) return absl::InvalidArgumentError("JPEG: a segment length is below 2");
    const bool sof = m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC;
    if (sof) {
      if (len < 7 || at + 7 > b.size()) break;
      return ImageSize{int(BigEndian(b, at + 5, 2)), int(BigEndian(b, at + 3, 2))};
    }
    at += len;
  }
  return absl::InvalidArgumentError("JPEG: no frame header (SOFn) found");
}

}  // namespace

absl::StatusOr<ImageSize> PeekImageSize(absl::string_view b) {
  if (b.size() >= 8 && b.substr(0, 8) == absl::string_view("\x89PNG\r\n\x1a\n", 8)) {
    if (b.size() < 24 || b.substr(12, 4) != "IHDR") {
      return absl::InvalidArgumentError("PNG: no IHDR header");
    }
    const uint32_t w = BigEndian(b, 16, 4), h = BigEndian(b, 20, 4);
    if (w == 0 || h == 0 || w > (1u << 30) || h > (1u << 30)) {
      return absl::InvalidArgumentError(absl::StrCat("PNG: header says ", w, "x", h));
    }
    return ImageSize{int(w), int(h)};
  }
  if (b.size() >= 3 && static_cast<unsigned char>(b[0]) == 0xFF &&
      static_cast<unsigned char>(b[1]) == 0xD8 && static_cast<unsigned char>(b[2]) == 0xFF) {
    return PeekJpegSize(b);
  }
  return absl::InvalidArgumentError("image bytes are neither PNG nor JPEG");
}

absl::StatusOr<std::string> EncodePng(const Image& img, int compression) {
  if (img.width <= 0 || img.height <= 0 || (img.channels != 1 && img.channels != 3) ||
      img.pixels.size() != size_t(img.width) * img.height * img.channels) {
    return absl::InvalidArgumentError("EncodePng: image has inconsistent size or channels");
  }
  return CatchCv("EncodePng", [&]() -> absl::StatusOr<std::string> {
    cv::Mat m(img.height, img.width, img.channels == 3 ? CV_8UC3 : CV_8UC1,
              const_cast<uint8_t*>(img.pixels.data()));
    cv::Mat bgr;
    if (img.channels == 3) {
      cv::cvtColor(m, bgr, cv::COLOR_RGB2BGR);
    } else {
      bgr = m;
    }
    std::vector<uchar> buf;
    if (!cv::imencode(".png", bgr, buf, {cv::IMWRITE_PNG_COMPRESSION, compression})) {
      return absl::InternalError("EncodePng: encoder failed");
    }
    return std::string(buf.begin(), buf.end());
  });
}

absl::StatusOr<Image> DecodePng(absl::string_view bytes, int max_side) {
  if (bytes.empty()) return absl::InvalidArgumentError("image bytes are empty");
  auto size = PeekImageSize(bytes);
  if (!size.ok()) return size.status();
  if (size->width > max_side || size->height > max_side) {
    return absl::InvalidArgumentError(absl::StrCat("image is ", size->width, "x", size->height,
                                                   ", larger than ", max_side, " a side"));
  }
  return CatchCv("image decode", [&]() -> absl::StatusOr<Image> {
    cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
    cv::Mat m = cv::imdecode(raw, cv::IMREAD_UNCHANGED);
    if (m.empty()) return absl::InvalidArgumentError("image bytes are not a decodable PNG or JPEG");
    if (m.depth() != CV_8U) return absl::InvalidArgumentError("image is not 8-bit");
    if (m.cols > max_side || m.rows > max_side) {
      return absl::InvalidArgumentError(
          absl::StrCat("image is ", m.cols, "x", m.rows, ", larger than ", max_side, " a side"));
    }
    cv::Mat rgb;
    int channels = 3;
    switch (m.channels()) {
      case 1:
        rgb = m;
        channels = 1;
        break;
      case 3:
        cv::cvtColor(m, rgb, cv::COLOR_BGR2RGB);
        break;
      case 4:
        cv::cvtColor(m, rgb, cv::COLOR_BGRA2RGB);
        break;
      default:
        return absl::InvalidArgumentError("image has an unsupported channel count");
    }
    Image img(rgb.cols, rgb.rows, channels);
    for (int y = 0; y < rgb.rows; ++y) {
      std::memcpy(img.row(y), rgb.ptr(y), size_t(rgb.cols) * channels);
    }
    return img;
  });
}

absl::StatusOr<Image> ReadPng(const std::string& path) {
  VICX_ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
  auto img = DecodePng(bytes);
  if (!img.ok()) return absl::DataLossError(absl::StrCat("'", path, "': ", img.status().message()));
  return img;
}

absl::Status WritePngAtomic(const std::string& path, const Image& img, int compression) {
  VICX_ASSIGN_OR_RETURN(std::string bytes, EncodePng(img, compression));
  return WriteFileAtomic(path, bytes);
}

absl::StatusOr<Image> MorphArm(const Image& img, int radius) {
  if (img.width <= 0 || img.height <= 0 || (img.channels != 1 && img.channels != 3) ||
      img.pixels.size() != size_t(img.width) * img.height * img.channels) {
    return absl::InvalidArgumentError("MorphArm: image has inconsistent size or channels");
  }
  if (radius < -16 || radius > 16)
    return absl::InvalidArgumentError("MorphArm: radius must be within -16..16");
  if (radius == 0) return img;
  return CatchCv("MorphArm", [&]() -> absl::StatusOr<Image> {
    Image out(img.width, img.height, img.channels);
    const cv::Mat in(img.height, img.width, img.channels == 3 ? CV_8UC3 : CV_8UC1,
                     const_cast<uint8_t*>(img.pixels.data()));
    cv::Mat dst(img.height, img.width, in.type(), out.pixels.data());
    const int r = radius > 0 ? radius : -radius;
    const cv::Mat kernel =
        cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1));
    if (radius > 0) {
      cv::dilate(in, dst, kernel);
    } else {
      cv::erode(in, dst, kernel);
    }
    return out;
  });
}

ImageSize FitWithin(ImageSize size, int max_side) {
  const int longer = std::max(size.width, size.height);
  if (max_side <= 0 || longer <= max_side) return size;
  const double scale = double(max_side) / double(longer);
  return {std::max(1, int(std::lround(size.width * scale))),
          std::max(1, int(std::lround(size.height * scale)))};
}

absl::StatusOr<Image> ShrinkToFit(Image img, int max_side) {
  if (img.width <= 0 || img.height <= 0 || (img.channels != 1 && img.channels != 3) ||
      img.pixels.size() != size_t(img.width) * img.height * img.channels) {
    return absl::InvalidArgumentError("ShrinkToFit: image has inconsistent size or channels");
  }
  const ImageSize to = FitWithin({img.width, img.height}, max_side);
  if (to.width == img.width && to.height == img.height) return img;
  return CatchCv("ShrinkToFit", [&]() -> absl::StatusOr<Image> {
    Image out(to.width, to.height, img.channels);
    const int type = img.channels == 3 ? CV_8UC3 : CV_8UC1;
    const cv::Mat in(img.height, img.width, type, img.pixels.data());
    cv::Mat dst(to.height, to.width, type, out.pixels.data());
    cv::resize(in, dst, dst.size(), 0, 0, cv::INTER_AREA);
    return out;
  });
}

absl::StatusOr<Image> ResizeImage(const Image& img, int width, int height) {
  if (img.width <= 0 || img.height <= 0 || (img.channels != 1 && img.channels != 3) ||
      img.pixels.size() != size_t(img.width) * img.height * img.channels) {
    return absl::InvalidArgumentError("ResizeImage: image has inconsistent size or channels");
  }
  if (width <= 0 || height <= 0 || width > kMaxImageSide || height > kMaxImageSide) {
    return absl::InvalidArgumentError(
        absl::StrCat("ResizeImage: target size ", width, " x ", height, " is out of range"));
  }
  if (width == img.width && height == img.height) return img;
  return CatchCv("ResizeImage", [&]() -> absl::StatusOr<Image> {
    Image out(width, height, img.channels);
    const int type = img.channels == 3 ? CV_8UC3 : CV_8UC1;
    const cv::Mat in(img.height, img.width, type, const_cast<uint8_t*>(img.pixels.data()));
    cv::Mat dst(height, width, type, out.pixels.data());
    const bool shrink = width <= img.width && height <= img.height;
    cv::resize(in, dst, dst.size(), 0, 0, shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
    return out;
  });
}

}  // namespace vicx
