#include "sonomap/pipeline/output_folder.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <utility>

namespace sonomap::pipeline {

Expected<OutputFolderLock> OutputFolderLock::acquire(const std::filesystem::path& dir) {
  const std::filesystem::path path = dir / kOutputLockFile;
  // Opening for writing also proves the folder is writable, before any frame is mapped.
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    return makeError("{}: cannot write to the output folder: {}", dir.string(),
                     std::strerror(errno));
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    char buffer[32] = {};
    const ssize_t n = ::pread(fd, buffer, sizeof buffer - 1, 0);
    ::close(fd);
    if (error == EWOULDBLOCK) {
      const std::string pid = n > 0 ? std::string(buffer, static_cast<std::size_t>(n)) : "?";
      return makeError(
          "{} is being written by another sonomap run (pid {}): wait for it to finish, or choose "
          "another output folder",
          dir.string(), pid.substr(0, pid.find('\n')));
    }
    return makeError("{}: cannot lock: {}", path.string(), std::strerror(error));
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd, 0) != 0 ||
      ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    const int error = errno;
    ::close(fd);
    return makeError("{}: cannot write: {}", path.string(), std::strerror(error));
  }
  return OutputFolderLock(fd);
}

OutputFolderLock::OutputFolderLock(OutputFolderLock&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)) {}

OutputFolderLock& OutputFolderLock::operator=(OutputFolderLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

OutputFolderLock::~OutputFolderLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the flock
}

std::size_t removeOutputs(const std::filesystem::path& dir, const std::vector<std::string>& names) {
  std::size_t removed = 0;
  std::error_code ec;
  for (const std::string& name : names) {
    const std::filesystem::path relative(name);
    const std::string last = relative.filename().string();
    if (const auto star = last.find('*'); star != std::string::npos) {
      const std::string prefix = last.substr(0, star), suffix = last.substr(star + 1);
      const std::filesystem::path folder = dir / relative.parent_path();
      for (const auto& entry : std::filesystem::directory_iterator(folder, ec)) {
        const std::string file = entry.path().filename().string();
        const bool match = file.size() >= prefix.size() + suffix.size() &&
                           file.compare(0, prefix.size(), prefix) == 0 &&
                           file.compare(file.size() - suffix.size(), suffix.size(), suffix) == 0;
        if (match && entry.is_regular_file(ec) && std::filesystem::remove(entry.path(), ec))
          ++removed;
      }
      continue;
    }
    const std::filesystem::path path = dir / relative;
    if (std::filesystem::is_regular_file(std::filesystem::symlink_status(path, ec)) &&
        std::filesystem::remove(path, ec))
      ++removed;
  }
  return removed;
}

}  // namespace sonomap::pipeline
