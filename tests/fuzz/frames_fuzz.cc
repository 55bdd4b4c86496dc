// Fuzz target: what a client sends the server as video frames. An input starting with 'I' is
// bare image bytes (PNG/JPEG decode, header size check); anything else is a serialized
// TranslateVideoRequest whose frames (and the masks they carry) are decoded and validated as
// the server does.
#include "proto/frame_codec.h"
#include "tests/fuzz/fuzz_input.h"
#include "vicx/v1/translator.pb.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const absl::string_view in = vicx::fuzz::Bytes(data, size);
  if (!in.empty() && in[0] == 'I') {
    (void)vicx::DecodePng(in.substr(1), 256);
    return 0;
  }
  vicx::v1::TranslateVideoRequest req;
  if (!req.ParseFromArray(data, int(size))) return 0;
  vicx::FrameLimits limits;
  limits.max_frames = 32;
  limits.max_side = 256;
  (void)vicx::DecodeFrames(req.frames(), limits);
  if (req.frames_size() == 0) return 0;
  auto first = vicx::FrameSize(req.frames(0), limits.max_side, "frames[0]");
  for (int i = 0; first.ok() && i < req.frames_size() && i < limits.max_frames; ++i) {
    if (!req.frames(i).mask().empty()) {
      (void)vicx::DecodeMaskOf(req.frames(i), i, *first, limits.max_side);
    }
  }
  return 0;
}
