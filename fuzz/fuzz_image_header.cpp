// libFuzzer target: the PNG/JPEG header reader that guards every image decode against
// decompression bombs (core/image_header.hpp). It must never read past the buffer (ASan), and a
// size it reports is a real one: both sides positive.
#include <cstddef>
#include <cstdint>

#include "sonomap/core/image_header.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto header = sonomap::imageSizeFromHeader(data, size);
  if (header && (header->width_px <= 0 || header->height_px <= 0)) __builtin_trap();
  return 0;
}
