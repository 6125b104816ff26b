#include "sonomap/core/image_header.hpp"

#include <algorithm>

namespace sonomap {

std::optional<ImageSize> imageSizeFromHeader(const std::uint8_t* b, std::size_t n) {
  const auto be16 = [&](std::size_t at) {
    return static_cast<std::uint32_t>((std::uint32_t{b[at]} << 8) | b[at + 1]);
  };
  const auto be32 = [&](std::size_t at) { return (be16(at) << 16) | be16(at + 2); };
  static constexpr std::uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  if (n >= 24 && std::equal(b, b + 8, kPngSignature)) {
    if (b[12] != 'I' || b[13] != 'H' || b[14] != 'D' || b[15] != 'R') return std::nullopt;
    const std::uint32_t w = be32(16);
    const std::uint32_t h = be32(20);
    if (w == 0 || h == 0 || w > 0x7FFFFFFFu || h > 0x7FFFFFFFu) return std::nullopt;
    return ImageSize{static_cast<int>(w), static_cast<int>(h)};
  }
  if (n >= 4 && b[0] == 0xFF && b[1] == 0xD8) {
    // Walk the marker segments up to the frame header (SOF0..SOF15 except DHT C4, JPG C8, DAC CC).
    std::size_t at = 2;
    while (at + 1 < n) {
      if (b[at] != 0xFF) return std::nullopt;
      const std::uint8_t marker = b[at + 1];
      if (marker == 0xFF) {  // fill byte
        ++at;
        continue;
      }
      at += 2;
      if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD8)) continue;  // no length
      if (marker == 0xD9 || marker == 0xDA) return std::nullopt;  // EOI / scan before a frame
      if (at + 2 > n) return std::nullopt;
      const std::uint32_t length = be16(at);
      if (length < 2) return std::nullopt;
      const bool sof =
          marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
      if (sof) {
        if (length < 7 || at + 7 > n) return std::nullopt;
        const std::uint32_t h = be16(at + 3);
        const std::uint32_t w = be16(at + 5);
        if (w == 0 || h == 0) return std::nullopt;  // height 0 (DNL): libjpeg refuses it too
        return ImageSize{static_cast<int>(w), static_cast<int>(h)};
      }
      at += length;
    }
  }
  return std::nullopt;
}

}  // namespace sonomap
