#pragma once
// A mapping run's hold on its output folder: one writer at a time (an advisory lock the kernel
// drops when the process dies, so a crash never leaves the folder locked), and the outputs of an
// earlier run cleared before a new one writes, so a folder never pairs a new map with an old
// report or old renders.

#include <filesystem>
#include <string>
#include <vector>

#include "sonomap/core/error.hpp"

namespace sonomap::pipeline {

/// Holds `dir`/.sonomap-lock locked (flock) while alive; movable, not copyable.
class OutputFolderLock {
 public:
  /// Locks `dir` (which must exist). Errors: the folder is not writable (with the system's
  /// reason), or another process holds the lock ("... is being written by sonomap (pid N)").
  [[nodiscard]] static Expected<OutputFolderLock> acquire(const std::filesystem::path& dir);
  OutputFolderLock(OutputFolderLock&& other) noexcept;
  OutputFolderLock& operator=(OutputFolderLock&& other) noexcept;
  OutputFolderLock(const OutputFolderLock&) = delete;
  OutputFolderLock& operator=(const OutputFolderLock&) = delete;
  ~OutputFolderLock();

 private:
  explicit OutputFolderLock(int fd) : fd_(fd) {}
  int fd_ = -1;
};

inline constexpr const char* kOutputLockFile = ".sonomap-lock";

/// Removes from `dir` the regular files named in `names` (relative paths; one "*" in the last
/// component matches any run of characters, e.g. "frames/frame_*.png"). Returns how many.
std::size_t removeOutputs(const std::filesystem::path& dir, const std::vector<std::string>& names);

}  // namespace sonomap::pipeline
