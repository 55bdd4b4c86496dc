// Fuzz target: a reference store, "manifest.json text\0shard-00000.bin bytes", written to a
// scratch directory and opened as the server opens a store (checksums off, so that mutated
// shards reach the header and index checks), then searched once.
#include <stdlib.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "core/base/file_util.h"
#include "core/data/store.h"
#include "tests/fuzz/fuzz_input.h"

namespace {

// One scratch directory per fuzzing process, removed at exit. Held by a pointer that is never
// freed, so that the exit handler cannot run after the string's destructor.
const std::string* scratch_dir = nullptr;

const std::string& ScratchDir() {
  if (scratch_dir == nullptr) {
    std::string tmpl = (std::filesystem::temp_directory_path() / "vicx-store-fuzz-XXXXXX").string();
    if (::mkdtemp(tmpl.data()) == nullptr) ::abort();
    scratch_dir = new std::string(tmpl);
    std::atexit([] { (void)vicx::RemoveAll(*scratch_dir); });
  }
  return *scratch_dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto [manifest, shard] = vicx::fuzz::SplitAtNul(vicx::fuzz::Bytes(data, size));
  const std::string& dir = ScratchDir();
  if (!vicx::WriteFilePlain(vicx::JoinPath(dir, "manifest.json"), manifest).ok() ||
      !vicx::WriteFilePlain(vicx::JoinPath(dir, "shard-00000.bin"), shard).ok()) {
    ::abort();  // the scratch directory itself failed: not an input's fault
  }
  auto store = vicx::ReferenceStore::Open(dir, /*verify_checksums=*/false);
  if (!store.ok()) return 0;
  std::vector<float> query(size_t((*store)->dim()), 0.0f);
  if (!query.empty()) query[0] = 1.0f;
  std::vector<std::vector<vicx::Hit>> hits;
  if ((*store)->Search(query.data(), 1, 5, {}, &hits, 1).ok()) {
    for (const vicx::Hit& h : hits[0]) {
      (void)(*store)->state(h);
      (void)(*store)->episode(h);
    }
  }
  return 0;
}
