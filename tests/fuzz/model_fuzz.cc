// Fuzz target: a model directory's two files, "model.json text\0model.safetensors bytes".
// Both are parsed on their own; when both parse, the engine is built from them (every tensor
// name and shape checked against the architecture), as Engine::Load does.
#include "core/base/safetensors.h"
#include "core/v2t/engine.h"
#include "core/v2t/model.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto [json_text, weights] = vicx::fuzz::SplitAtNul(vicx::fuzz::Bytes(data, size));
  auto meta = vicx::v2t::DecodeModelJson(json_text, "model.json");
  auto tensors = vicx::DecodeSafetensors(weights, "model.safetensors");
  if (meta.ok() && tensors.ok()) (void)vicx::v2t::Engine::FromTensors(*meta, *tensors);
  return 0;
}
