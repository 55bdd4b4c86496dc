// Files on disk: atomic writes, whole-file reads, directory helpers.
//
// Every file VICX produces becomes visible under its final name only when complete: single
// files are written to a temporary name, fsynced and renamed (WriteFileAtomic); multi-file
// units (a dataset episode) are written into a temporary directory that is synced and renamed
// (RenameDir). A crash or a full disk therefore never leaves a half-written file behind a
// final name, and readers can trust that what exists is whole.
#pragma once

#include <string>
#include <vector>
#include "absl/strings/string_view.h"

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace vicx {

// Writes `data` to `path` atomically (temp file + fsync + rename + directory fsync).
absl::Status WriteFileAtomic(const std::string& path, absl::string_view data);

// Writes all of `data` to `fd` (retrying short writes and EINTR); `path` names it in errors.
absl::Status WriteAll(int fd, absl::string_view data, const std::string& path);

// Creates (or truncates) `path` and writes `data` with no fsync, for files inside a
// directory that is made visible atomically later.
absl::Status WriteFilePlain(const std::string& path, absl::string_view data);

absl::StatusOr<std::string> ReadFile(const std::string& path);

// Creates `path` and its parents; OK if it already exists as a directory.
absl::Status MakeDirs(const std::string& path);

// Renames a directory into place atomically; fails (never replaces) if `to` exists.
absl::Status RenameDir(const std::string& from, const std::string& to);

// Removes a file or a directory tree; OK if it does not exist.
absl::Status RemoveAll(const std::string& path);

bool PathExists(const std::string& path);
bool IsDirectory(const std::string& path);

// Names (not paths) of the entries of `dir`, sorted.
absl::StatusOr<std::vector<std::string>> ListDir(const std::string& dir);

std::string JoinPath(absl::string_view a, absl::string_view b);
// A bare file name (no directory part, not "." or ".."): what a manifest may name beside itself,
// so that it cannot point elsewhere.
bool IsPlainFileName(absl::string_view name);

// Holds an exclusive advisory lock on `path` (created if missing) while alive, so that two
// processes never write the same output directory at once.
class FileLock {
 public:
  static absl::StatusOr<FileLock> Acquire(const std::string& path);
  FileLock(FileLock&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  FileLock& operator=(FileLock&&) = delete;
  ~FileLock();

 private:
  explicit FileLock(int fd) : fd_(fd) {}
  int fd_;
};

}  // namespace vicx
