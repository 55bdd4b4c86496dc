#include "core/image.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "core/file_util.h"
#include "core/status_macros.h"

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

}  // namespace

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

absl::StatusOr<Image> DecodePng(absl::string_view bytes) {
  if (bytes.empty()) return absl::InvalidArgumentError("image bytes are empty");
  return CatchCv("image decode", [&]() -> absl::StatusOr<Image> {
    cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
    cv::Mat m = cv::imdecode(raw, cv::IMREAD_UNCHANGED);
    if (m.empty()) return absl::InvalidArgumentError("image bytes are not a decodable PNG or JPEG");
    if (m.depth() != CV_8U) return absl::InvalidArgumentError("image is not 8-bit");
    if (m.cols > kMaxImageSide || m.rows > kMaxImageSide) {
      return absl::InvalidArgumentError(
          absl::StrCat("image is ", m.cols, "x", m.rows, ", larger than ", kMaxImageSide));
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
    const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1));
    if (radius > 0) {
      cv::dilate(in, dst, kernel);
    } else {
      cv::erode(in, dst, kernel);
    }
    return out;
  });
}

}  // namespace vicx
