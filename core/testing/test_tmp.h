// A fresh scratch directory per test, under the build tree's test-tmp (or /tmp).
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace vicx::testing {

inline std::string ScratchDir() {
  const char* base = std::getenv("VICX_TEST_TMP");
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path p = std::filesystem::path(base ? base : "/tmp/vicx-test") /
                            (std::string(info->test_suite_name()) + "." + info->name());
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

}  // namespace vicx::testing
