// The request's segmentation step: full-scene frames -> arm-only frames (core/image/segment.h,
// or the server's learned segmenter, core/segmenter/arm_segmenter.h), configured from
// vicx.v1.Segmentation and checked once per request.
#pragma once

#include <memory>
#include <string>
#include <variant>

#include "absl/status/statusor.h"
#include "core/image/image.h"
#include "core/image/segment.h"
#include "core/segmenter/arm_segmenter.h"
#include "proto/frame_codec.h"
#include "vicx/v1/translator.pb.h"

namespace vicx::server {

class Segmenter {
 public:
  // None for arm-only input; for FULL_SCENE, the configured method (INVALID_ARGUMENT naming
  // options.segmentation.* when it is missing or malformed). `learned` is the server's learned
  // segmenter (null: none loaded), which METHOD_LEARNED and an unset method use; METHOD_LEARNED
  // without one is FAILED_PRECONDITION naming the server's flag.
  static absl::StatusOr<Segmenter> FromOptions(const vicx::v1::TranslateOptions& options,
                                               const FrameLimits& limits,
                                               std::shared_ptr<const ArmSegmenter> learned);

  bool active() const { return !std::holds_alternative<std::monostate>(method_); }
  // The arm-only version of `frame` (returned unchanged when inactive), or with `mask` the
  // robot mask it found (what a model that reads masks is fed); `field` names it in errors
  // ("frames[3]").
  absl::StatusOr<Image> Apply(const Image& frame, const std::string& field,
                              bool mask = false) const;

 private:
  std::variant<std::monostate, BackgroundSegmentation, ColorKeySegmentation,
               std::shared_ptr<const ArmSegmenter>>
      method_;
};

}  // namespace vicx::server
