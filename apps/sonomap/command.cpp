#include "command.hpp"

#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <fstream>

namespace sonomap::app {

std::string cpuModelName() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  }
  return "unknown";
}

namespace {
std::filesystem::path normalizedPath(const std::filesystem::path& p) {
  std::error_code ec;
  std::filesystem::path normal = std::filesystem::weakly_canonical(p, ec);
  if (ec) normal = std::filesystem::absolute(p, ec);
  return normal.lexically_normal();
}
}  // namespace

bool sameFile(const std::filesystem::path& a, const std::filesystem::path& b) {
  std::error_code ec;
  if (std::filesystem::exists(a, ec) && std::filesystem::exists(b, ec)) {
    const bool same = std::filesystem::equivalent(a, b, ec);
    if (!ec) return same;
  }
  return normalizedPath(a) == normalizedPath(b);
}

Status checkOutputsSpareInputs(const std::vector<PathArgument>& inputs,
                               const std::vector<PathArgument>& outputs) {
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const PathArgument& out = outputs[i];
    std::error_code ec;
    if (out.path.empty() || std::filesystem::is_character_file(out.path, ec)) continue;
    for (const PathArgument& in : inputs) {
      if (!in.path.empty() && sameFile(out.path, in.path)) {
        return makeError(
            "{} {} is the same file as the input {} {}: refusing to overwrite an input", out.option,
            out.path.string(), in.option, in.path.string());
      }
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (!outputs[j].path.empty() && sameFile(out.path, outputs[j].path)) {
        return makeError("{} {} is the same file as {} {}: refusing to write one over the other",
                         out.option, out.path.string(), outputs[j].option,
                         outputs[j].path.string());
      }
    }
  }
  return {};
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
