#include "core/base/file_util.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/testing/test_tmp.h"

namespace vicx {
namespace {

TEST(FileUtil, AtomicWriteReplacesAndLeavesNoTemp) {
  const std::string dir = testing::ScratchDir();
  const std::string path = JoinPath(dir, "f.txt");
  ASSERT_TRUE(WriteFileAtomic(path, "one").ok());
  ASSERT_TRUE(WriteFileAtomic(path, "two").ok());
  EXPECT_EQ(*ReadFile(path), "two");
  EXPECT_EQ(ListDir(dir)->size(), 1u);
}

TEST(FileUtil, UnwritableDirectoryIsAClearError) {
  if (::geteuid() == 0) {
    // root ignores permission bits; a path under a regular file fails for everyone.
    const std::string dir = testing::ScratchDir();
    ASSERT_TRUE(WriteFileAtomic(JoinPath(dir, "file"), "x").ok());
    absl::Status st = WriteFileAtomic(JoinPath(dir, "file/sub.txt"), "y");
    EXPECT_FALSE(st.ok());
    EXPECT_NE(st.message().find("file/sub.txt"), absl::string_view::npos);
    return;
  }
  const std::string dir = testing::ScratchDir();
  ASSERT_EQ(::chmod(dir.c_str(), 0500), 0);
  absl::Status st = WriteFileAtomic(JoinPath(dir, "x.txt"), "y");
  EXPECT_EQ(st.code(), absl::StatusCode::kPermissionDenied);
  ::chmod(dir.c_str(), 0700);
}

TEST(FileUtil, RenameDirRefusesToOverwrite) {
  const std::string dir = testing::ScratchDir();
  ASSERT_TRUE(MakeDirs(JoinPath(dir, "a")).ok());
  ASSERT_TRUE(MakeDirs(JoinPath(dir, "b")).ok());
  EXPECT_EQ(RenameDir(JoinPath(dir, "a"), JoinPath(dir, "b")).code(),
            absl::StatusCode::kAlreadyExists);
  EXPECT_TRUE(RenameDir(JoinPath(dir, "a"), JoinPath(dir, "c")).ok());
  EXPECT_TRUE(IsDirectory(JoinPath(dir, "c")));
}

TEST(FileUtil, ReadMissingFileIsNotFound) {
  EXPECT_EQ(ReadFile("/nonexistent/x").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace vicx
