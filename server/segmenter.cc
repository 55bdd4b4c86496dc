#include "server/segmenter.h"

#include "absl/strings/str_cat.h"

namespace vicx::server {

namespace pb = vicx::v1;

absl::StatusOr<Segmenter> Segmenter::FromOptions(const pb::TranslateOptions& o,
                                                 const FrameLimits& limits,
                                                 std::shared_ptr<const ArmSegmenter> learned) {
  Segmenter s;
  if (o.input_kind() != pb::INPUT_KIND_FULL_SCENE) return s;
  const pb::Segmentation& seg = o.segmentation();
  switch (seg.method()) {
    case pb::Segmentation::METHOD_LEARNED:
      if (learned == nullptr) {
        return absl::FailedPreconditionError(
            "options.segmentation.method: METHOD_LEARNED needs a learned segmenter, and this "
            "server was started without one (vicx-server --segmenter DIR)");
      }
      s.method_ = std::move(learned);
      return s;
    case pb::Segmentation::METHOD_BACKGROUND: {
      if (seg.threshold() > 255) {
        return absl::InvalidArgumentError("options.segmentation.threshold: must be within 0..255");
      }
      auto bg = DecodeFrame(seg.background(), limits.max_side, "options.segmentation.background");
      if (!bg.ok()) return bg.status();
      s.method_ =
          BackgroundSegmentation{std::move(*bg), seg.threshold() ? int(seg.threshold()) : 30};
      return s;
    }
    case pb::Segmentation::METHOD_COLOR_KEY: {
      if (seg.key_colors_rgb().empty()) {
        return absl::InvalidArgumentError(
            "options.segmentation.key_colors_rgb: at least one robot colour (0xRRGGBB)");
      }
      if (seg.hue_tolerance() > 90) {
        return absl::InvalidArgumentError(
            "options.segmentation.hue_tolerance: must be within 0..90");
      }
      ColorKeySegmentation key;
      for (int i = 0; i < seg.key_colors_rgb_size(); ++i) {
        const uint32_t c = seg.key_colors_rgb(i);
        if (c > 0xFFFFFF) {
          return absl::InvalidArgumentError(
              absl::StrCat("options.segmentation.key_colors_rgb[", i, "]: not 0xRRGGBB"));
        }
        key.colors.push_back({uint8_t(c >> 16), uint8_t(c >> 8), uint8_t(c)});
      }
      if (seg.hue_tolerance() != 0) key.hue_tolerance = int(seg.hue_tolerance());
      s.method_ = std::move(key);
      return s;
    }
    case pb::Segmentation::METHOD_UNSPECIFIED:
      if (learned != nullptr) {
        s.method_ = std::move(learned);
        return s;
      }
      return absl::InvalidArgumentError(
          "options.segmentation.method: FULL_SCENE input needs one (BACKGROUND or COLOR_KEY; "
          "LEARNED on a server started with --segmenter)");
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("options.segmentation.method: unknown value ", int(seg.method())));
  }
}

absl::StatusOr<Image> Segmenter::Apply(const Image& frame, const std::string& field,
                                       bool mask) const {
  absl::StatusOr<Image> out = frame;
  if (const auto* bg = std::get_if<BackgroundSegmentation>(&method_)) {
    out = mask ? MaskByBackground(frame, *bg) : SegmentByBackground(frame, *bg);
  } else if (const auto* key = std::get_if<ColorKeySegmentation>(&method_)) {
    out = mask ? MaskByColorKey(frame, *key) : SegmentByColorKey(frame, *key);
  } else if (const auto* net = std::get_if<std::shared_ptr<const ArmSegmenter>>(&method_)) {
    out = (*net)->Mask(frame);
    if (out.ok() && !mask) out = ArmOnlyUnderMask(frame, *out);
  }
  if (!out.ok()) {
    return absl::Status(out.status().code(), absl::StrCat(field, ": ", out.status().message()));
  }
  return out;
}

}  // namespace vicx::server
