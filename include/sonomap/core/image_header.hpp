#pragma once
// Image size from an encoded file's header, without decoding: lets readers refuse a
// decompression bomb before the decoder allocates it (io's frame readers, perception's images).

#include <cstddef>
#include <cstdint>
#include <optional>

namespace sonomap {

struct ImageSize {
  int width_px = 0;
  int height_px = 0;
};

/// Width and height from the header of a PNG (IHDR) or JPEG (SOF0..SOF15 frame header) in memory;
/// nullopt for other formats or a header that cannot be read (the decoder then reports the file
/// as corrupt).
[[nodiscard]] std::optional<ImageSize> imageSizeFromHeader(const std::uint8_t* bytes,
                                                           std::size_t size);

}  // namespace sonomap
