// main() for fuzz targets built without libFuzzer (the ordinary and ASan builds): runs the
// target once on every file named or found in the directories named, so that the seed corpus
// and every crash ever found stay regression tests in ctest. An empty run fails: a corpus that
// went missing must not pass.
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "core/base/file_util.h"
#include "tests/fuzz/fuzz_input.h"

int main(int argc, char** argv) {
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    if (!vicx::IsDirectory(argv[i])) {
      files.emplace_back(argv[i]);  // a file; ReadFile below says if it is not one
      continue;
    }
    auto names = vicx::ListDir(argv[i]);
    if (!names.ok()) {
      std::fprintf(stderr, "%s: %s\n", argv[0], std::string(names.status().message()).c_str());
      return 2;
    }
    for (const std::string& n : *names) files.push_back(vicx::JoinPath(argv[i], n));
  }
  if (files.empty()) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR|FILE...  (no inputs found)\n", argv[0]);
    return 2;
  }
  std::sort(files.begin(), files.end());
  for (const std::string& f : files) {
    auto bytes = vicx::ReadFile(f);
    if (!bytes.ok()) {
      std::fprintf(stderr, "%s: %s\n", argv[0], std::string(bytes.status().message()).c_str());
      return 2;
    }
    LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(bytes->data()), bytes->size());
  }
  std::printf("%s: %zu inputs ran\n", argv[0], files.size());
  return 0;
}
