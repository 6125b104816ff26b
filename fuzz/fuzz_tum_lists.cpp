// libFuzzer target: the TUM RGB-D list parsers (rgb.txt / depth.txt and groundtruth.txt). The
// first byte picks the parser; the rest is the file's text.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "file_reading.hpp"  // src/io

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  namespace detail = sonomap::io::detail;
  if (data[0] & 1) {
    auto poses = detail::parseTumGroundTruth(text, "groundtruth.txt");
    if (!poses) {
      if (poses.error().message.rfind("groundtruth.txt: ", 0) != 0) __builtin_trap();
      return 0;
    }
    for (std::size_t i = 1; i < poses->size(); ++i)
      if (!((*poses)[i - 1].timestamp_s < (*poses)[i].timestamp_s)) __builtin_trap();
    // Interpolation between accepted samples must stay finite.
    if (!poses->empty()) {
      const double t = poses->front().timestamp_s * 0.5 + poses->back().timestamp_s * 0.5;
      const auto T = sonomap::io::interpolatePose(*poses, t, 1e300);
      if (T && !T->matrix().allFinite()) __builtin_trap();
    }
  } else {
    auto list = detail::parseTumImageList(text, "rgb.txt");
    if (!list) {
      if (list.error().message.rfind("rgb.txt: ", 0) != 0) __builtin_trap();
      return 0;
    }
    for (std::size_t i = 1; i < list->size(); ++i)
      if (!((*list)[i - 1].timestamp_s < (*list)[i].timestamp_s)) __builtin_trap();
  }
  return 0;
}
