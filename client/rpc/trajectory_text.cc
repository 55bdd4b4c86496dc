#include "client/rpc/trajectory_text.h"

#include "absl/strings/str_format.h"

namespace vicx {

namespace pb = vicx::v1;

std::string TrajectoryCsv(const pb::TranslateVideoResponse& r) {
  std::string out = "frame,x,y,z,gripper\n";
  for (int i = 0; i < r.states_size(); ++i) {
    const auto& s = r.states(i);
    absl::StrAppendFormat(&out, "%d,%.6f,%.6f,%.6f,%.6f\n", i, s.x(), s.y(), s.z(), s.gripper());
  }
  return out;
}

std::string TrajectoryJson(const pb::TranslateVideoResponse& r) {
  std::string out = absl::StrFormat(
      "{\n  \"model_id\": \"%s\",\n  \"store_id\": \"%s\",\n  \"num_refs\": %d,\n"
      "  \"units\": \"metres; gripper opening 0..1\",\n  \"states\": [",
      r.model_id(), r.store_id(), r.num_refs());
  for (int i = 0; i < r.states_size(); ++i) {
    const auto& s = r.states(i);
    absl::StrAppendFormat(&out, "%s\n    [%.6f, %.6f, %.6f, %.6f]", i ? "," : "", s.x(), s.y(),
                          s.z(), s.gripper());
  }
  absl::StrAppendFormat(
      &out,
      "\n  ],\n  \"timings_ms\": {\"decode\": %.3f, \"encode\": %.3f, "
      "\"retrieve\": %.3f, \"queue\": %.3f, \"model\": %.3f, \"total\": %.3f}\n}\n",
      r.timings().decode_ms(), r.timings().encode_ms(), r.timings().retrieve_ms(),
      r.timings().queue_ms(), r.timings().model_ms(), r.timings().total_ms());
  return out;
}

}  // namespace vicx
