#include "core/calibration/gripper_head.h"

#include <algorithm>
#include <cmath>
#include <tuple>

#include "absl/strings/str_cat.h"

namespace vicx::calib {
namespace {

constexpr int kAlignRows = 4;  // the fingertips' column is the arm's centre over these

// The arm mask of a frame, addressed in the head's pixels: a frame of another size is sampled
// (nearest) as if it had been resized to image_width x image_height.
class ArmMask {
 public:
  ArmMask(const GripperHead& h, const Image& img) : h_(h), img_(img) {}

  bool operator()(int x, int y) const {
    if (x < 0 || y < 0 || x >= h_.image_width || y >= h_.image_height) return false;
    const int fx = int(int64_t(x) * img_.width / h_.image_width);
    const int fy = int(int64_t(y) * img_.height / h_.image_height);
    const uint8_t* p = img_.row(fy) + size_t(fx) * img_.channels;
    for (int c = 0; c < img_.channels; ++c) {
      if (p[c] > h_.foreground_threshold) return true;
    }
    return false;
  }

 private:
  const GripperHead& h_;
  const Image& img_;
};

}  // namespace

absl::Status ValidateGripperHead(const GripperHead& h) {
  if (!h.enabled) return absl::OkStatus();
  auto bad = [](const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat("gripper_head: ", what));
  };
  if (h.image_width < 1 || h.image_width > kMaxImageSide || h.image_height < 1 ||
      h.image_height > kMaxImageSide) {
    return bad(absl::StrCat("image size ", h.image_width, "x", h.image_height, " is outside 1..",
                            kMaxImageSide));
  }
  for (double v : h.camera) {
    if (!std::isfinite(v)) return bad("camera has a non-finite entry");
  }
  for (const auto& [name, v, lo] : {std::tuple{"search_half_width", h.search_half_width, 1},
                                    {"search_above", h.search_above, 0},
                                    {"search_below", h.search_below, 1},
                                    {"crop_width", h.crop_width, 1},
                                    {"crop_height", h.crop_height, 1}}) {
    if (v < lo || v > kMaxHeadGeometry) {
      return bad(absl::StrCat(name, " = ", v, " is outside ", lo, "..", kMaxHeadGeometry));
    }
  }
  if (h.foreground_threshold < 0 || h.foreground_threshold > 254) {
    return bad(
        absl::StrCat("foreground_threshold = ", h.foreground_threshold, " is outside 0..254"));
  }
  if (h.weights.size() != size_t(h.crop_width) * h.crop_height) {
    return bad(absl::StrCat("weights has ", h.weights.size(), " values, the ", h.crop_width, "x",
                            h.crop_height, " crop needs ", h.crop_width * h.crop_height));
  }
  for (float w : h.weights) {
    if (!std::isfinite(w)) return bad("weights has a non-finite value");
  }
  if (!std::isfinite(h.bias)) return bad("bias is not finite");
  return absl::OkStatus();
}

std::optional<std::array<double, 2>> FindFingertips(const GripperHead& h, const Image& arm_only,
                                                    const std::array<double, 3>& hand) {
  if (arm_only.empty() || arm_only.width < 1 || arm_only.height < 1) return std::nullopt;
  const std::array<double, 2> uv = ProjectPoint(h.camera, hand);
  if (!std::isfinite(uv[0]) || !std::isfinite(uv[1])) return std::nullopt;
  if (uv[0] < 0 || uv[0] >= h.image_width || uv[1] < 0 || uv[1] >= h.image_height) {
    return std::nullopt;
  }
  const int u = int(uv[0]), v = int(uv[1]);
  const ArmMask arm(h, arm_only);
  const int x0 = std::max(0, u - h.search_half_width);
  const int x1 = std::min(h.image_width - 1, u + h.search_half_width);
  const int y0 = std::max(0, v - h.search_above);
  const int y1 = std::min(h.image_height - 1, v + h.search_below);

  // The lowest row of the window with arm in it (two pixels, so that one stray pixel of noise
  // does not count).
  int bottom = -1;
  for (int y = y1; y >= y0 && bottom < 0; --y) {
    int n = 0;
    for (int x = x0; x <= x1; ++x) n += arm(x, y);
    if (n >= 2) bottom = y;
  }
  if (bottom < 0) return std::nullopt;
  double sum = 0;
  int n = 0;
  for (int y = std::max(y0, bottom - kAlignRows + 1); y <= bottom; ++y) {
    for (int x = x0; x <= x1; ++x) {
      if (arm(x, y)) {
        sum += x;
        ++n;
      }
    }
  }
  return std::array<double, 2>{sum / n, double(bottom)};
}

std::optional<std::vector<float>> GripperCrop(const GripperHead& h, const Image& arm_only,
                                              const std::array<double, 3>& hand) {
  const std::optional<std::array<double, 2>> tips = FindFingertips(h, arm_only, hand);
  if (!tips) return std::nullopt;
  const ArmMask arm(h, arm_only);
  const int cx = int(std::lround((*tips)[0])), bottom = int((*tips)[1]);
  std::vector<float> crop(size_t(h.crop_width) * h.crop_height);
  const int top = bottom - h.crop_height + 1, left = cx - h.crop_width / 2;
  for (int r = 0; r < h.crop_height; ++r) {
    for (int c = 0; c < h.crop_width; ++c) {
      crop[size_t(r) * h.crop_width + c] = arm(left + c, top + r) ? 1.0f : 0.0f;
    }
  }
  return crop;
}

double GripperOpeningOfCrop(const GripperHead& h, const std::vector<float>& crop) {
  double y = h.bias;
  const size_t n = std::min(crop.size(), h.weights.size());
  for (size_t i = 0; i < n; ++i) y += double(h.weights[i]) * crop[i];
  return std::clamp(y, 0.0, 1.0);
}

std::optional<double> ReadGripperOpening(const GripperHead& h, const Image& arm_only,
                                         const std::array<double, 3>& hand) {
  if (h.weights.size() != size_t(h.crop_width) * h.crop_height) return std::nullopt;
  const std::optional<std::vector<float>> crop = GripperCrop(h, arm_only, hand);
  if (!crop) return std::nullopt;
  return GripperOpeningOfCrop(h, *crop);
}

}  // namespace vicx::calib
