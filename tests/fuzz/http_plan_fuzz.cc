// Fuzz target: everything an HTTP planner endpoint can send back: the raw HTTP/1.1 response
// (status line, headers, Content-Length or chunked body), then the JSON plan in it.
#include "client/rpc/http_wire.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto resp = vicx::ParseHttpResponse(vicx::fuzz::Bytes(data, size));
  if (resp.ok()) (void)vicx::ParsePlanResponse(*resp, "planner http://fuzz");
  return 0;
}
