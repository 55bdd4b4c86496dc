// Fuzz target: a model directory's two files, "model.json text\0model.safetensors bytes".
// Both are parsed on their own; when both parse, the engine is built from them (every tensor
// name and shape checked against the architecture), as Engine::Load does. A model with a
// gripper head also reads a frame made of the weights' bytes at a few hand positions, so that
// any camera and geometry that validates is run.
#include <array>

#include "core/image/image.h"
#include "core/base/safetensors.h"
#include "core/v2t/engine.h"
#include "core/v2t/model.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto [json_text, weights] = vicx::fuzz::SplitAtNul(vicx::fuzz::Bytes(data, size));
  auto meta = vicx::v2t::DecodeModelJson(json_text, "model.json");
  auto tensors = vicx::DecodeSafetensors(weights, "model.safetensors");
  if (meta.ok() && tensors.ok()) (void)vicx::v2t::Engine::FromTensors(*meta, *tensors);
  if (meta.ok() && meta->gripper.enabled) {
    vicx::Image frame(16, 12, 3);
    for (size_t i = 0; i < frame.pixels.size() && i < weights.size(); ++i) {
      frame.pixels[i] = uint8_t(weights[i]);
    }
    for (const std::array<double, 3>& hand :
         {std::array<double, 3>{0, 0, 0}, {0.1, -0.2, 0.3}, {-1e300, 1e300, 0.5}, {0.5, 0.5, -2}}) {
      (void)vicx::v2t::ReadGripperOpening(meta->gripper, frame, hand);
    }
  }
  return 0;
}
