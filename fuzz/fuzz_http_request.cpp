// libFuzzer target: the request line and path parsing of `sonomap view`'s HTTP server, which
// reads whatever a local process sends. Whatever the bytes, a parsed request has a non-empty
// method and target without spaces, and a sanitized path never leaves the served folder.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "http_request.hpp"  // apps/sonomap

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view head(reinterpret_cast<const char*>(data), size);
  using sonomap::app::parseRequestLine;
  using sonomap::app::sanitizePath;
  // The target alone, too: the path rules get inputs that need not form a request line.
  for (const std::string_view target : {head, std::string_view()}) {
    const auto segments = sanitizePath(target);
    if (!segments) continue;
    for (const auto& s : *segments) {
      if (s.empty() || s == "." || s == ".." ||
          s.find_first_of(std::string_view("/\\\0", 3)) != std::string::npos)
        __builtin_trap();
    }
  }
  const auto request = parseRequestLine(head);
  if (!request) return 0;
  if (request->method.empty() || request->target.empty()) __builtin_trap();
  if (request->method.find(' ') != std::string::npos ||
      request->target.find(' ') != std::string::npos)
    __builtin_trap();
  if (request->target.find("\r\n") != std::string::npos) __builtin_trap();
  (void)sanitizePath(request->target);
  return 0;
}
