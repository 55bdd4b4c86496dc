// The encoder implementations (one file each) and the input check they share.
#pragma once

#include <memory>

#include "absl/status/status.h"
#include "core/base/status_macros.h"
#include "core/encoders/encoder.h"

namespace vicx::encoders {

absl::Status CheckInput(const Image& img);

std::unique_ptr<ImageEncoder> MakeSilhouette();
std::unique_ptr<ImageEncoder> MakeSilhouetteMask();
std::unique_ptr<ImageEncoder> MakeHog();
std::unique_ptr<ImageEncoder> MakeSkeleton();

}  // namespace vicx::encoders
