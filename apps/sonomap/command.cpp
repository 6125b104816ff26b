#include "command.hpp"

#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <fstream>

namespace sonomap::app {

std::filesystem::path userModelsDir() {
  if (const char* xdg = std::getenv("XDG_DATA_HOME"); xdg != nullptr && *xdg != '\0') {
    return std::filesystem::path(xdg) / "sonomap" / "models";
  }
  const char* home = std::getenv("HOME");
  return std::filesystem::path(home != nullptr && *home != '\0' ? home : ".") / ".local" / "share" /
         "sonomap" / "models";
}

std::string cpuModelName() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  }
  return "unknown";
}

void fail(const Error& error) {
  std::fprintf(stderr, "sonomap: error: %s\n", error.message.c_str());
  throw CLI::RuntimeError(1);
}

namespace {
Expected<std::size_t> parseIndex(std::string_view text, std::string_view whole) {
  std::size_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size()) {
    return makeError("--frames '{}': '{}' is not a frame number", whole, text);
  }
  return value;
}
}  // namespace

Expected<FrameRange> parseFrameRange(const std::string& text) {
  const auto colon = text.find(':');
  if (colon == std::string::npos) {
    return makeError("--frames '{}': expected A:B (A inclusive, B exclusive)", text);
  }
  FrameRange range;
  const std::string_view first(text.data(), colon);
  const std::string_view last(text.data() + colon + 1, text.size() - colon - 1);
  if (!first.empty()) {
    auto v = parseIndex(first, text);
    if (!v) return v.error();
    range.first = *v;
  }
  if (!last.empty()) {
    auto v = parseIndex(last, text);
    if (!v) return v.error();
    range.last = *v;
  }
  if (range.last <= range.first) {
    return makeError("--frames '{}': the range is empty (B must be greater than A)", text);
  }
  return range;
}

}  // namespace sonomap::app
