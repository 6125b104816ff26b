#pragma once
// Reading color images and writing category label images and overlays (PNG), for the segment
// command and for debugging; OpenCV stays private to the perception module.

#include <cstdint>
#include <filesystem>

#include "sonomap/core/error.hpp"
#include "sonomap/core/image.hpp"

namespace sonomap::perception {

/// Largest image readColorImage decodes (64 megapixels): the size is read from the PNG (IHDR) or
/// JPEG (frame header) header first, so a small file announcing 20000x20000 is refused before the
/// decoder allocates gigabytes. Other formats rely on OpenCV's own limit (2^30 pixels).
inline constexpr std::int64_t kMaxImagePixels = 64'000'000;

/// Reads a color image (any format OpenCV imgcodecs reads) as RGB. Errors name the file; an image
/// above kMaxImagePixels: "<file>: image is WxH (N megapixels), above the limit of 64 megapixels".
[[nodiscard]] Expected<Image<Rgb8>> readColorImage(const std::filesystem::path& path);

/// Writes an 8-bit single-channel PNG (value = category id, 255 unknown), atomically.
[[nodiscard]] Status writeLabelPng(const std::filesystem::path& path,
                                   const Image<std::uint8_t>& labels);

/// Writes an RGB image as PNG, atomically.
[[nodiscard]] Status writeColorPng(const std::filesystem::path& path, const Image<Rgb8>& image);

struct OverlayOptions {
  float label_opacity = 0.55f;  ///< weight of the category color over the image
  bool legend = true;           ///< draw a legend of the categories present (and unknown)
};

/// The image blended with the category colors (core/category.hpp kCategoryColors; unknown is
/// left as the image, darkened), plus a legend in the top-left corner.
[[nodiscard]] Image<Rgb8> renderCategoryOverlay(const Image<Rgb8>& image,
                                                const Image<std::uint8_t>& labels,
                                                const OverlayOptions& options = {});

/// The category colors alone (unknown black), e.g. for side-by-side figures.
[[nodiscard]] Image<Rgb8> colorizeCategories(const Image<std::uint8_t>& labels);

}  // namespace sonomap::perception
