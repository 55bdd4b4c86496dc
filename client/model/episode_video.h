// One recorded episode as the calibration tools translate it: its frames read as the model
// reads them (the robot masks when its encoder reads masks) and encoded by the translator, as
// the server encodes a request's frames.
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "core/translator/translator.h"

namespace vicx {

// DATASET/episodes/EPISODE, encoded by `tr`.
absl::StatusOr<EncodedVideo> EncodeEpisode(const Translator& tr, const std::string& dataset,
                                           const std::string& episode);

}  // namespace vicx
