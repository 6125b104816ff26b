#pragma once

#include <filesystem>
#include <functional>
#include <ostream>
#include <string_view>

#include "sonomap/core/error.hpp"

namespace sonomap {

/// Writes a file so that `path` only ever holds a complete file: `writer` fills a temporary file
/// beside it (same directory, hence same file system), which is flushed, synced and renamed over
/// `path`. On any failure the temporary file is removed and `path` is left as it was.
///
/// What `path` already is decides how it is written:
/// - missing or a regular file: atomically, as above;
/// - a symbolic link (or a chain of them): the link is followed and the file it names is written
///   atomically beside itself, so the link stays a link (a dangling link creates its target);
/// - a character device (/dev/null, a terminal) or a FIFO: written through directly (no
///   temporary, no rename), so the node stays what it is;
/// - a directory, a block device or a socket: an error naming `path`.
[[nodiscard]] Status writeFileAtomically(const std::filesystem::path& path,
                                         const std::function<Status(std::ostream&)>& writer);

/// "a directory", "a character device", "a FIFO", "a block device", "a socket", "a symbolic
/// link", "a regular file", "a missing file" or "an unknown kind of file", for messages such as
/// "x.smap: not a regular file (a FIFO)".
[[nodiscard]] std::string_view fileTypeName(std::filesystem::file_type type);

/// For a file about to be read: a directory is "`path`: is a directory", any other non-regular
/// file (device, FIFO, socket) "`path`: not a regular file (a FIFO)", so that a reader never
/// blocks on a FIFO or reads /dev/zero forever. A missing file (or one whose type cannot be
/// read) passes: the reader reports it in its own words.
[[nodiscard]] Status checkRegularFileForReading(const std::filesystem::path& path);

}  // namespace sonomap
