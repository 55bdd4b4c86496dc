// `make_tiny_bundle DIR`: writes the tests' tiny model and store (see tiny_bundle.h) for test
// programs in other languages (tests/python/grpc_wire_test.py).
#include <cstdio>

#include "server/test/tiny_bundle.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_tiny_bundle DIR\n");
    return 2;
  }
  auto b = vicx::server::testing::MakeTinyBundle(argv[1]);
  if (!b.ok()) {
    std::fprintf(stderr, "make_tiny_bundle: %s\n", std::string(b.status().message()).c_str());
    return 1;
  }
  std::printf("model %s\nstore %s\n", b->model_dir.c_str(), b->store_dir.c_str());
  return 0;
}
