// A TranslateVideoResponse as text for people and other programs: CSV (frame, x, y, z,
// gripper) or JSON (the states with the model and store ids and the server's stage timings).
// What `vicx translate` prints or writes.
#pragma once

#include <string>

#include "vicx/v1/translator.pb.h"

namespace vicx {

std::string TrajectoryCsv(const vicx::v1::TranslateVideoResponse& response);
std::string TrajectoryJson(const vicx::v1::TranslateVideoResponse& response);

}  // namespace vicx
