#include "core/encoders/encoder.h"

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/encoders/pose_cnn.h"
#include "core/encoders/registry.h"

namespace vicx {

namespace encoders {

absl::Status CheckInput(const Image& img) {
  if (img.width < 8 || img.height < 8 || img.width > kMaxImageSide || img.height > kMaxImageSide ||
      (img.channels != 1 && img.channels != 3) ||
      img.pixels.size() != size_t(img.width) * img.height * img.channels) {
    return absl::InvalidArgumentError(absl::StrCat("encoder input must be an 8..", kMaxImageSide,
                                                   " px RGB or gray image with consistent size"));
  }
  return absl::OkStatus();
}

}  // namespace encoders

std::string EncoderId::ToString() const {
  return absl::StrCat(name, "/v", version, "[", params, "]{", fitted_sha256, "}");
}

std::vector<std::string> EncoderNames() {
  return {"silhouette", "silhouette-mask", "hog", "skeleton", kPoseCnnName};
}

absl::StatusOr<std::unique_ptr<ImageEncoder>> MakeEncoder(const std::string& name) {
  if (name == "silhouette") return encoders::MakeSilhouette();
  if (name == "silhouette-mask") return encoders::MakeSilhouetteMask();
  if (name == "hog") return encoders::MakeHog();
  if (name == "skeleton") return encoders::MakeSkeleton();
  if (name == kPoseCnnName) {
    VICX_ASSIGN_OR_RETURN(std::string path, FindLearnedEncoder(kPoseCnnName, ""));
    return MakePoseCnnEncoder(path);
  }
  if (absl::StartsWith(name, absl::StrCat(kPoseCnnName, ":"))) {
    return MakePoseCnnEncoder(name.substr(sizeof(kPoseCnnName)));
  }
  return absl::InvalidArgumentError(absl::StrCat(
      "unknown encoder '", name, "' (known: ", absl::StrJoin(EncoderNames(), ", "), ")"));
}

absl::StatusOr<std::unique_ptr<ImageEncoder>> MakeEncoderFor(const std::string& recorded_id) {
  const std::string name = recorded_id.substr(0, recorded_id.find('/'));
  if (name == kPoseCnnName) {
    // A learned encoder is its weights: find the file whose sha256 the id records (an id
    // without one can only be a mismatch, which the comparison below reports).
    const size_t open = recorded_id.rfind('{');
    const std::string sha = open == std::string::npos
                                ? ""
                                : recorded_id.substr(open + 1, recorded_id.size() - open - 2);
    auto path = FindLearnedEncoder(name, sha);
    if (!path.ok()) {
      return absl::FailedPreconditionError(absl::StrCat(
          "recorded encoder '", recorded_id, "' is not available: ", path.status().message()));
    }
    VICX_ASSIGN_OR_RETURN(auto enc, MakePoseCnnEncoder(*path));
    if (enc->id().ToString() != recorded_id) {
      return absl::FailedPreconditionError(absl::StrCat("encoder mismatch: data was built with '",
                                                        recorded_id, "', ", *path, " is '",
                                                        enc->id().ToString(), "'"));
    }
    return enc;
  }
  auto enc = MakeEncoder(name);
  if (!enc.ok()) {
    return absl::FailedPreconditionError(
        absl::StrCat("recorded encoder '", recorded_id, "' is not available in this build"));
  }
  if ((*enc)->id().ToString() != recorded_id) {
    return absl::FailedPreconditionError(
        absl::StrCat("encoder mismatch: data was built with '", recorded_id, "', this build's is '",
                     (*enc)->id().ToString(), "'; rebuild the store or model with this build"));
  }
  return enc;
}

}  // namespace vicx
