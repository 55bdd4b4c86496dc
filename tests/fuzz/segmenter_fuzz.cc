// Fuzz target: the learned arm segmenter's weights file (segmenter.safetensors). When it loads
// (every tensor present with its shape), a small frame's logits are computed with it.
#include "core/segmenter/arm_segmenter.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto seg = vicx::ArmSegmenter::FromBytes(std::string(vicx::fuzz::Bytes(data, size)),
                                           "segmenter.safetensors");
  if (!seg.ok()) return 0;
  vicx::Image frame(16, 16, 3);
  for (size_t i = 0; i < frame.pixels.size(); i += 5) frame.pixels[i] = 180;
  (void)(*seg)->Logits(frame);
  return 0;
}
