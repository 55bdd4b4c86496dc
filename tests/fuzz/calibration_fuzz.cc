// Fuzz target: a model's calibration, "calibration.json text\0its weights file's bytes". The
// JSON is parsed; a gripper head's weights are then decoded from the bytes as ReadCalibration
// does, past the file's size and sha256 check (which only a matching file passes: the record is
// set to the bytes given, so the decoding behind it is reached), and a head that validates reads
// a frame made of those bytes at a few hand positions, so that any camera and geometry is run.
#include <array>

#include "core/base/sha256.h"
#include "core/calibration/calibration.h"
#include "core/image/image.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto [json_text, tensors] = vicx::fuzz::SplitAtNul(vicx::fuzz::Bytes(data, size));
  auto c = vicx::calib::DecodeCalibrationJson(json_text, "calibration.json");
  if (!c.ok() || !c->gripper.enabled) return 0;
  c->tensors_size = tensors.size();
  c->tensors_sha256 = vicx::Sha256Hex(tensors);
  if (!vicx::calib::DecodeCalibrationTensors(tensors, "calibration.safetensors", &*c).ok()) {
    return 0;
  }
  vicx::Image frame(16, 12, 3);
  for (size_t i = 0; i < frame.pixels.size() && i < tensors.size(); ++i) {
    frame.pixels[i] = uint8_t(tensors[i]);
  }
  for (const std::array<double, 3>& hand :
       {std::array<double, 3>{0, 0, 0}, {0.1, -0.2, 0.3}, {-1e300, 1e300, 0.5}, {0.5, 0.5, -2}}) {
    (void)vicx::calib::ReadGripperOpening(c->gripper, frame, hand);
  }
  return 0;
}
