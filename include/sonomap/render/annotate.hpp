#pragma once
// Drawing helpers for figures: text (OpenCV Hershey fonts, antialiased), a material legend,
// caption bars, side-by-side composition, and atomic PNG writing.

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "sonomap/core/category.hpp"
#include "sonomap/core/error.hpp"
#include "sonomap/core/image.hpp"

namespace sonomap::render {

/// A pixel rectangle (x, y of the top-left corner).
struct PixelRect {
  int x = 0;
  int y = 0;
  int width = 0;
  int height = 0;
};

/// Draws `text` with its baseline-left corner at (x, y); `scale` 1.0 is about 22 px tall.
/// Returns the text's width in pixels. Clipped at the image border.
int drawText(Image<Rgb8>& image, const std::string& text, int x, int y, double scale = 0.6,
             Rgb8 color = {0, 0, 0}, int thickness = 1);
/// Width and height (ascent + descent) of `text` as drawText would draw it.
[[nodiscard]] std::array<int, 2> textSize(const std::string& text, double scale = 0.6,
                                          int thickness = 1);
/// Fills a rectangle (clipped), blending `color` at `opacity` over the image.
void fillRect(Image<Rgb8>& image, const PixelRect& rect, Rgb8 color, float opacity = 1.0f);
/// Draws a 1-pixel rectangle outline (clipped).
void strokeRect(Image<Rgb8>& image, const PixelRect& rect, Rgb8 color);

/// One legend row.
struct LegendEntry {
  std::uint8_t category = kUnknownLabel;  ///< 0..7 or 255 (unknown)
  Rgb8 color;
  std::string text;  ///< e.g. "wall (concrete)  41.2%"
};

/// Rows for the categories with a non-zero count (index 8 = unknown, listed last), each
/// "name (material)" plus, when `percentages`, the share of the total count. Counts as in
/// MapViewStats::category_voxels. `unknown_color` is the swatch for unknown.
[[nodiscard]] std::vector<LegendEntry> categoryLegendEntries(
    const std::array<std::size_t, kNumCategories + 1>& counts, bool percentages = true,
    Rgb8 unknown_color = {128, 128, 128});

struct LegendStyle {
  double text_scale = 0.55;
  int swatch_px = 18;
  int padding_px = 10;
  int row_gap_px = 6;
  std::string title = "Materials";  ///< empty: no title row
  Rgb8 background = {255, 255, 255};
  Rgb8 text_color = {20, 20, 20};
  Rgb8 border = {90, 90, 90};
  bool horizontal = false;  ///< entries in one row (title first) instead of one per row
  int column_gap_px = 28;   ///< horizontal: space between entries
};

/// A legend image and where each swatch is (same order as the entries).
struct Legend {
  Image<Rgb8> image;
  std::vector<PixelRect> swatches;
};

/// Renders a boxed legend: optional title, then one row per entry (swatch + text), or all in one
/// row when style.horizontal.
[[nodiscard]] Legend renderLegend(const std::vector<LegendEntry>& entries,
                                  const LegendStyle& style = {});

/// Copies `src` into `dst` with its top-left corner at (x, y) (clipped); returns the rectangle
/// actually covered.
PixelRect paste(Image<Rgb8>& dst, const Image<Rgb8>& src, int x, int y);

/// Splits `text` at spaces into lines no wider than `max_width_px` (a longer word stays whole).
[[nodiscard]] std::vector<std::string> wrapText(const std::string& text, int max_width_px,
                                                double scale = 0.6, int thickness = 1);

/// A text scale that reads well on an image of this size: 0.6 at 1280 px wide, clamped to
/// [0.35, 1.2].
[[nodiscard]] double textScaleFor(int width_px, int height_px);

/// `image` with a bar of `lines` of text added above (`on_top`) or below it; lines wider than
/// the image are wrapped at spaces.
[[nodiscard]] Image<Rgb8> addCaption(const Image<Rgb8>& image,
                                     const std::vector<std::string>& lines, bool on_top = false,
                                     double text_scale = 0.6, Rgb8 bar = {255, 255, 255},
                                     Rgb8 text_color = {20, 20, 20});

/// Images side by side (tops aligned, `gap_px` of `background` between them).
[[nodiscard]] Image<Rgb8> hconcat(const std::vector<const Image<Rgb8>*>& images, int gap_px = 8,
                                  Rgb8 background = {255, 255, 255});
/// Images stacked vertically (left aligned).
[[nodiscard]] Image<Rgb8> vconcat(const std::vector<const Image<Rgb8>*>& images, int gap_px = 8,
                                  Rgb8 background = {255, 255, 255});

/// Writes an RGB image as PNG atomically (encoded in memory, then writeFileAtomically). Errors
/// name the file: empty image, encoding or write failure.
[[nodiscard]] Status writePng(const Image<Rgb8>& image, const std::filesystem::path& path);

}  // namespace sonomap::render
