#include "core/image/segment.h"

#include <cstring>

#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"

namespace vicx {
namespace {

cv::Mat Wrap(const Image& img) {
  return cv::Mat(img.height, img.width, CV_8UC3, const_cast<uint8_t*>(img.pixels.data()));
}

absl::Status CheckRgb(const Image& img, const char* what) {
  if (img.empty() || img.channels != 3 || img.pixels.size() != size_t(img.width) * img.height * 3) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": an RGB image is required"));
  }
  return absl::OkStatus();
}

// Opens the mask: drops specks smaller than the kernel.
cv::Mat Opened(cv::Mat mask) {
  cv::morphologyEx(mask, mask, cv::MORPH_OPEN,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3)));
  return mask;
}

Image ToImage(const cv::Mat& mask) {
  Image out(mask.cols, mask.rows, 1);
  for (int y = 0; y < mask.rows; ++y) std::memcpy(out.row(y), mask.ptr<uint8_t>(y), mask.cols);
  return out;
}

// The frame's pixels under the mask, black elsewhere.
Image KeepUnder(const Image& frame, const cv::Mat& mask) {
  Image out(frame.width, frame.height, 3);
  for (int y = 0; y < frame.height; ++y) {
    const uint8_t* m = mask.ptr<uint8_t>(y);
    const uint8_t* src = frame.row(y);
    uint8_t* dst = out.row(y);
    for (int x = 0; x < frame.width; ++x) {
      if (m[x]) std::memcpy(dst + 3 * x, src + 3 * x, 3);
    }
  }
  return out;
}

absl::StatusOr<cv::Mat> BackgroundMask(const Image& frame, const BackgroundSegmentation& s) {
  if (absl::Status st = CheckRgb(frame, "frame"); !st.ok()) return st;
  if (absl::Status st = CheckRgb(s.background, "background"); !st.ok()) return st;
  if (s.background.width != frame.width || s.background.height != frame.height) {
    return absl::InvalidArgumentError(absl::StrCat("background: is ", s.background.width, "x",
                                                   s.background.height, ", the frame is ",
                                                   frame.width, "x", frame.height));
  }
  if (s.threshold < 0 || s.threshold > 255) {
    return absl::InvalidArgumentError("threshold: must be within 0..255");
  }
  cv::Mat diff;
  cv::absdiff(Wrap(frame), Wrap(s.background), diff);
  std::vector<cv::Mat> ch;
  cv::split(diff, ch);
  cv::Mat m = cv::max(cv::max(ch[0], ch[1]), ch[2]);
  return Opened(m > s.threshold);
}

absl::StatusOr<cv::Mat> ColorKeyMask(const Image& frame, const ColorKeySegmentation& s) {
  if (absl::Status st = CheckRgb(frame, "frame"); !st.ok()) return st;
  if (s.colors.empty()) return absl::InvalidArgumentError("colors: at least one robot colour");
  if (s.hue_tolerance < 0 || s.hue_tolerance > 90) {
    return absl::InvalidArgumentError("hue_tolerance: must be within 0..90");
  }
  cv::Mat hsv;
  cv::cvtColor(Wrap(frame), hsv, cv::COLOR_RGB2HSV);
  cv::Mat mask = cv::Mat::zeros(frame.height, frame.width, CV_8U);
  for (const auto& c : s.colors) {
    cv::Mat px(1, 1, CV_8UC3, cv::Scalar(c[0], c[1], c[2])), key;
    cv::cvtColor(px, key, cv::COLOR_RGB2HSV);
    const int hue = key.at<cv::Vec3b>(0, 0)[0];
    for (int y = 0; y < frame.height; ++y) {
      const cv::Vec3b* row = hsv.ptr<cv::Vec3b>(y);
      uint8_t* m = mask.ptr<uint8_t>(y);
      for (int x = 0; x < frame.width; ++x) {
        const int dh = std::abs(int(row[x][0]) - hue);
        const int d = std::min(dh, 180 - dh);  // hue is circular
        if (d <= s.hue_tolerance && row[x][1] >= s.min_saturation && row[x][2] >= s.min_value) {
          m[x] = 255;
        }
      }
    }
  }
  return Opened(mask);
}

}  // namespace

absl::StatusOr<Image> SegmentByBackground(const Image& frame, const BackgroundSegmentation& s) {
  auto mask = BackgroundMask(frame, s);
  if (!mask.ok()) return mask.status();
  return KeepUnder(frame, *mask);
}

absl::StatusOr<Image> SegmentByColorKey(const Image& frame, const ColorKeySegmentation& s) {
  auto mask = ColorKeyMask(frame, s);
  if (!mask.ok()) return mask.status();
  return KeepUnder(frame, *mask);
}

absl::StatusOr<Image> MaskByBackground(const Image& frame, const BackgroundSegmentation& s) {
  auto mask = BackgroundMask(frame, s);
  if (!mask.ok()) return mask.status();
  return ToImage(*mask);
}

absl::StatusOr<Image> MaskByColorKey(const Image& frame, const ColorKeySegmentation& s) {
  auto mask = ColorKeyMask(frame, s);
  if (!mask.ok()) return mask.status();
  return ToImage(*mask);
}

absl::StatusOr<Image> ArmOnlyUnderMask(const Image& frame, const Image& mask) {
  if (absl::Status st = CheckRgb(frame, "ArmOnlyUnderMask"); !st.ok()) return st;
  if (mask.channels != 1 || mask.width != frame.width || mask.height != frame.height ||
      mask.pixels.size() != size_t(mask.width) * mask.height) {
    return absl::InvalidArgumentError(absl::StrCat(
        "ArmOnlyUnderMask: the mask (", mask.width, " x ", mask.height, " x ", mask.channels,
        ") is not one channel of the frame's size (", frame.width, " x ", frame.height, ")"));
  }
  return KeepUnder(
      frame, cv::Mat(mask.height, mask.width, CV_8UC1, const_cast<uint8_t*>(mask.pixels.data())));
}

}  // namespace vicx
