// Files on disk: atomic writes, whole-file reads, directory helpers.
//
// Every file VICX produces is written to a temporary name in the same directory, fsynced, and
// renamed into place, so a crash or a full disk never leaves a half-written file under the
// final name. Readers can therefore trust that a file which exists is complete.
#pragma once

#include <string>
#include <vector>
#include "absl/strings/string_view.h"

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace vicx {

// Writes `data` to `path` atomically (temp file + fsync + rename + directory fsync).
absl::Status WriteFileAtomic(const std::string& path, absl::string_view data);

absl::StatusOr<std::string> ReadFile(const std::string& path);

// Creates `path` and its parents; OK if it already exists as a directory.
absl::Status MakeDirs(const std::string& path);

// Renames a directory into place atomically; fails if `to` exists.
absl::Status RenameDir(const std::string& from, const std::string& to);

// Removes a file or a directory tree; OK if it does not exist.
absl::Status RemoveAll(const std::string& path);

bool PathExists(const std::string& path);
bool IsDirectory(const std::string& path);

// Names (not paths) of the entries of `dir`, sorted.
absl::StatusOr<std::vector<std::string>> ListDir(const std::string& dir);

std::string JoinPath(absl::string_view a, absl::string_view b);

}  // namespace vicx
