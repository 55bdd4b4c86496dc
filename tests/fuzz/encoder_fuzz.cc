// Fuzz target: a learned encoder's weights file (pose-cnn's encoder.safetensors). When it loads
// (every tensor present with its shape), a small arm-only frame is encoded with it.
#include "core/encoders/pose_cnn.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto enc = vicx::PoseCnnEncoderFromBytes(std::string(vicx::fuzz::Bytes(data, size)),
                                           "encoder.safetensors");
  if (!enc.ok()) return 0;
  vicx::Image frame(24, 20, 3);
  for (size_t i = 0; i < frame.pixels.size(); i += 7) frame.pixels[i] = 200;
  vicx::ImageFeatures f;
  (void)(*enc)->Encode(frame, &f);
  return 0;
}
