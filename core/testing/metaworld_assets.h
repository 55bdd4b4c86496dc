// Where the tests find Meta-World's scene files: test data beside the repository
// (../shared/metaworld-assets), never copied into it, or $VICX_METAWORLD_ASSETS. Tests that need
// them skip with a message when the folder is absent.
#pragma once

#include <cstdlib>
#include <string>

namespace vicx::testing {

inline std::string MetaWorldAssetsDir() {
  const char* env = std::getenv("VICX_METAWORLD_ASSETS");
  return env != nullptr && *env != '\0' ? env : VICX_METAWORLD_ASSETS;
}

}  // namespace vicx::testing
