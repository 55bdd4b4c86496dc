// Frozen image encoders: arm-only frame -> patch features on a spatial grid + a global feature.
//
// V2T-ICON retrieves references by the cosine similarity of global features and reads the
// patch grid as its image tokens (the paper uses DINOv2's patch tokens and CLS). Encoders here
// have no learned weights that training updates; what defines one (name, version, parameters,
// the sha256 of any fitted data) is its EncoderId, which every store and model records and
// which is compared exactly on load so that features from different encoders never mix.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/encoders/arm_mask.h"
#include "core/image/image.h"

namespace vicx {

struct EncoderId {
  std::string name;           // e.g. "silhouette"
  int version = 1;            // bumped whenever outputs change for the same input
  std::string params;         // canonical "key=value,..." string
  std::string fitted_sha256;  // sha256 of fitted data (e.g. a PCA basis); empty if none

  std::string ToString() const;  // "name/v1[params]{sha}" - what stores and models record
  bool operator==(const EncoderId& o) const { return ToString() == o.ToString(); }
};

struct ImageFeatures {
  int grid_h = 0, grid_w = 0, patch_dim = 0;
  std::vector<float> patches;  // [grid_h * grid_w * patch_dim], row-major over the grid
  std::vector<float> global;   // [global_dim], L2-normalised (cosine = dot product)
  // Not the encoder's: the frame's arm mask on the reference store's mask grid, which
  // Translator::Encode adds when the store keeps masks (the context gate's re-ranking reads
  // it); empty otherwise.
  ArmMask arm_mask;
};

class ImageEncoder {
 public:
  virtual ~ImageEncoder() = default;
  virtual const EncoderId& id() const = 0;
  virtual int global_dim() const = 0;
  virtual int grid_h() const = 0;
  virtual int grid_w() const = 0;
  virtual int patch_dim() const = 0;
  // `arm_only`: RGB, robot pixels on black, any size (resampled internally). Deterministic.
  // An encoder that reads masks is given the frame's robot mask instead (1 channel, 255
  // robot) wherever one exists; a frame without one is read by its non-black pixels.
  virtual absl::Status Encode(const Image& arm_only, ImageFeatures* out) const = 0;
  // Whether this encoder is fed the robot mask rather than the arm-only frame. The arm-only
  // frame cannot tell a dark link from the black background; the mask can.
  virtual bool reads_mask() const { return false; }
};

// Known encoders: "silhouette" (the default), "silhouette-mask" (silhouette fed the robot mask),
// "hog", "skeleton" and the learned "pose-cnn" (core/encoders/pose_cnn.h). A learned encoder's
// name finds its weights on the encoder search path; "pose-cnn:FILE" names the file itself.
std::vector<std::string> EncoderNames();
inline constexpr char kDefaultEncoder[] = "silhouette";
absl::StatusOr<std::unique_ptr<ImageEncoder>> MakeEncoder(const std::string& name);

// Makes the encoder a store or model was built with, or an error if this build's encoder of
// that name would produce different features (version or parameters differ).
absl::StatusOr<std::unique_ptr<ImageEncoder>> MakeEncoderFor(const std::string& recorded_id);

}  // namespace vicx
