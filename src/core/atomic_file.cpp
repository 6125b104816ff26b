#include "sonomap/core/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <system_error>

namespace sonomap {
namespace {

namespace fs = std::filesystem;

// Makes the temporary name unique per process and call, so concurrent writers never collide.
fs::path temporaryPathFor(const fs::path& path) {
  static std::atomic<unsigned> counter{0};
  return path.parent_path() /
         fmt::format(".{}.tmp.{}.{}", path.filename().string(), ::getpid(), counter.fetch_add(1));
}

bool syncFile(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return false;
  const bool ok = ::fsync(fd) == 0;
  ::close(fd);
  return ok;
}

/// Follows `path` through symbolic links (relative ones relative to the link's folder) to the
/// file that is really written; `path` itself when it is not a link.
Expected<fs::path> followLinks(const fs::path& path) {
  constexpr int kMaxLinks = 40;  // as Linux's ELOOP limit
  fs::path target = path;
  for (int hops = 0; hops < kMaxLinks; ++hops) {
    std::error_code ec;
    if (fs::symlink_status(target, ec).type() != fs::file_type::symlink) return target;
    const fs::path link = fs::read_symlink(target, ec);
    if (ec) {
      return makeError("{}: cannot read the symbolic link {}: {}", path.string(), target.string(),
                       ec.message());
    }
    target = link.is_absolute() ? link : target.parent_path() / link;
  }
  return makeError("{}: too many levels of symbolic links", path.string());
}

/// The stream failed (whatever the writer said): the system's reason, e.g. "No space left on
/// device", read from errno right after the failing write.
Error streamFailure(const fs::path& path) {
  const int error = errno;
  if (error != 0) return makeError("{}: write failed: {}", path.string(), std::strerror(error));
  return makeError("{}: write failed (disk full?)", path.string());
}

/// A character device or FIFO is written as it is: no temporary file, no rename.
Status writeThrough(const fs::path& path, const fs::path& target,
                    const std::function<Status(std::ostream&)>& writer) {
  std::ofstream out(target, std::ios::binary | std::ios::out);
  if (!out)
    return makeError("{}: cannot open for writing: {}", path.string(), std::strerror(errno));
  errno = 0;
  Status status = writer(out);
  out.flush();
  if (!out) status = streamFailure(path);
  return status;
}

Status writeReplacing(const fs::path& path, const fs::path& target,
                      const std::function<Status(std::ostream&)>& writer) {
  const fs::path dir = target.parent_path().empty() ? "." : target.parent_path();
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    return makeError("{}: cannot write, directory {} does not exist", path.string(), dir.string());
  }
  const fs::path tmp = temporaryPathFor(target);
  Status status;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      return makeError("{}: cannot open temporary file {} for writing", path.string(),
                       tmp.string());
    }
    errno = 0;
    status = writer(out);
    out.flush();
    if (!out) status = streamFailure(path);
  }
  if (status.ok() && !syncFile(tmp)) {
    status = makeError("{}: fsync of the temporary file failed", path.string());
  }
  if (status.ok()) {
    fs::rename(tmp, target, ec);
    if (ec) {
      status =
          makeError("{}: cannot rename temporary file into place: {}", path.string(), ec.message());
    }
  }
  if (!status.ok()) fs::remove(tmp, ec);
  return status;
}

}  // namespace

std::string_view fileTypeName(fs::file_type type) {
  switch (type) {
    case fs::file_type::regular:
      return "a regular file";
    case fs::file_type::directory:
      return "a directory";
    case fs::file_type::symlink:
      return "a symbolic link";
    case fs::file_type::block:
      return "a block device";
    case fs::file_type::character:
      return "a character device";
    case fs::file_type::fifo:
      return "a FIFO";
    case fs::file_type::socket:
      return "a socket";
    case fs::file_type::not_found:
      return "a missing file";
    default:
      return "an unknown kind of file";
  }
}

Status checkRegularFileForReading(const fs::path& path) {
  std::error_code ec;
  const fs::file_type type = fs::status(path, ec).type();
  switch (type) {
    case fs::file_type::regular:
    case fs::file_type::not_found:
    case fs::file_type::none:  // the type could not be read: the reader reports why
      return {};
    case fs::file_type::directory:
      return makeError("{}: is a directory", path.string());
    default:
      return makeError("{}: not a regular file ({})", path.string(), fileTypeName(type));
  }
}

Status writeFileAtomically(const fs::path& path,
                           const std::function<Status(std::ostream&)>& writer) {
  const Expected<fs::path> target = followLinks(path);
  if (!target) return target.error();
  std::error_code ec;
  const fs::file_type type = fs::status(*target, ec).type();
  switch (type) {
    case fs::file_type::not_found:
    case fs::file_type::regular:
      return writeReplacing(path, *target, writer);
    case fs::file_type::character:
    case fs::file_type::fifo:
      return writeThrough(path, *target, writer);
    case fs::file_type::directory:
      return makeError("{}: is a directory, cannot write a file in its place", path.string());
    case fs::file_type::none:
      return makeError("{}: cannot write: {}", path.string(), ec.message());
    default:
      return makeError("{}: not a regular file ({}); refusing to write to it", path.string(),
                       fileTypeName(type));
  }
}

}  // namespace sonomap
