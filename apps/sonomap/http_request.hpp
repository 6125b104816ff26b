#pragma once
// The request parsing of `sonomap view`'s HTTP server, apart so that it can be fuzzed
// (fuzz/fuzz_http_request.cpp): it reads bytes from any local process.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace sonomap::app {

struct HttpRequest {
  std::string method;
  std::string target;
};

/// The request line of `head` (the bytes up to the blank line): "METHOD TARGET HTTP/1.x";
/// nullopt when it is not one (missing parts, another protocol version).
[[nodiscard]] std::optional<HttpRequest> parseRequestLine(std::string_view head);

/// The path of a request target split into segments, percent-decoded, query and fragment
/// dropped, "" and "." segments skipped; nullopt when it is not a plain path below the root
/// ("..", NUL, backslashes, malformed escapes, not starting with '/'). No segment is empty, ".",
/// "..", or holds '/', '\\' or NUL.
[[nodiscard]] std::optional<std::vector<std::string>> sanitizePath(std::string_view target);

}  // namespace sonomap::app
