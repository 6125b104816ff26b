#include "sonomap/render/annotate.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sonomap/core/atomic_file.hpp"

namespace sonomap::render {

namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

cv::Mat wrap(Image<Rgb8>& image) { return {image.height(), image.width(), CV_8UC3, image.data()}; }

}  // namespace

int drawText(Image<Rgb8>& image, const std::string& text, int x, int y, double scale, Rgb8 color,
             int thickness) {
  if (image.empty() || text.empty()) return 0;
  cv::Mat mat = wrap(image);
  // The buffer is RGB; OpenCV only sees three channels, so the color goes in RGB order.
  cv::putText(mat, text, cv::Point(x, y), kFont, scale, cv::Scalar(color.r, color.g, color.b),
              thickness, cv::LINE_AA);
  return textSize(text, scale, thickness)[0];
}

std::array<int, 2> textSize(const std::string& text, double scale, int thickness) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, thickness, &baseline);
  return {size.width, size.height + baseline};
}

void fillRect(Image<Rgb8>& image, const PixelRect& rect, Rgb8 color, float opacity) {
  const int x0 = std::max(0, rect.x);
  const int y0 = std::max(0, rect.y);
  const int x1 = std::min(image.width(), rect.x + rect.width);
  const int y1 = std::min(image.height(), rect.y + rect.height);
  const float a = std::clamp(opacity, 0.0f, 1.0f);
  const auto mix = [a](std::uint8_t dst, std::uint8_t src) {
    return static_cast<std::uint8_t>(
        std::lround(a * static_cast<float>(src) + (1.0f - a) * static_cast<float>(dst)));
  };
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      Rgb8& p = image(x, y);
      p = a >= 1.0f ? color : Rgb8{mix(p.r, color.r), mix(p.g, color.g), mix(p.b, color.b)};
    }
  }
}

void strokeRect(Image<Rgb8>& image, const PixelRect& rect, Rgb8 color) {
  fillRect(image, {rect.x, rect.y, rect.width, 1}, color);
  fillRect(image, {rect.x, rect.y + rect.height - 1, rect.width, 1}, color);
  fillRect(image, {rect.x, rect.y, 1, rect.height}, color);
  fillRect(image, {rect.x + rect.width - 1, rect.y, 1, rect.height}, color);
}

std::vector<LegendEntry> categoryLegendEntries(
    const std::array<std::size_t, kNumCategories + 1>& counts, bool percentages,
    Rgb8 unknown_color) {
  std::size_t total = 0;
  for (const std::size_t c : counts) total += c;
  std::vector<LegendEntry> entries;
  for (int i = 0; i <= kNumCategories; ++i) {
    const std::size_t n = counts[static_cast<std::size_t>(i)];
    if (n == 0) continue;
    LegendEntry e;
    if (i < kNumCategories) {
      e.category = static_cast<std::uint8_t>(i);
      e.color = kCategoryColors[static_cast<std::size_t>(i)];
      e.text = fmt::format("{} ({})", kCategoryNames[static_cast<std::size_t>(i)],
                           kCategoryDefaultMaterial[static_cast<std::size_t>(i)]);
    } else {
      e.category = kUnknownLabel;
      e.color = unknown_color;
      e.text = "unknown";
    }
    if (percentages) {
      e.text +=
          fmt::format("  {:.1f}%", 100.0 * static_cast<double>(n) / static_cast<double>(total));
    }
    entries.push_back(std::move(e));
  }
  return entries;
}

Legend renderLegend(const std::vector<LegendEntry>& entries, const LegendStyle& style) {
  const int pad = style.padding_px;
  const int sw = style.swatch_px;
  const int text_h = textSize("Ag", style.text_scale)[1];
  const int cell = std::max(sw, text_h);
  const double title_scale = style.text_scale * 1.1;
  const int title_thickness = title_scale >= 0.5 ? 2 : 1;
  const auto title_size = style.title.empty() ? std::array<int, 2>{0, 0}
                                              : textSize(style.title, title_scale, title_thickness);
  std::vector<int> entry_w;
  for (const auto& e : entries) entry_w.push_back(sw + 8 + textSize(e.text, style.text_scale)[0]);
  const int rows = static_cast<int>(entries.size());

  int width = 0;
  int height = 0;
  if (style.horizontal) {
    width = title_size[0] + (style.title.empty() ? 0 : style.column_gap_px);
    for (const int w : entry_w) width += w + style.column_gap_px;
    if (rows) width -= style.column_gap_px;
    height = std::max(cell, title_size[1]);
  } else {
    width = title_size[0];
    for (const int w : entry_w) width = std::max(width, w);
    const int title_h = style.title.empty() ? 0 : title_size[1] + 8;
    height = title_h + rows * (cell + style.row_gap_px) - (rows ? style.row_gap_px : 0);
  }
  Legend legend;
  legend.image = Image<Rgb8>(width + 2 * pad, height + 2 * pad, style.background);
  strokeRect(legend.image, {0, 0, legend.image.width(), legend.image.height()}, style.border);

  // Text baseline of a cell whose top is at y: the text's box centered on the cell.
  const int descent = text_h - textSize("A", style.text_scale)[1];
  const auto baseline = [&](int y) { return y + (cell + text_h) / 2 - descent; };
  int x = pad;
  int y = pad;
  if (!style.title.empty()) {
    if (style.horizontal) {
      drawText(legend.image, style.title, x, baseline(y), title_scale, style.text_color,
               title_thickness);
      x += title_size[0] + style.column_gap_px;
    } else {
      drawText(legend.image, style.title, x, y + textSize("A", title_scale, title_thickness)[1],
               title_scale, style.text_color, title_thickness);
      y += title_size[1] + 8;
    }
  }
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const auto& e = entries[i];
    const PixelRect swatch{x, y + (cell - sw) / 2, sw, sw};
    fillRect(legend.image, swatch, e.color);
    strokeRect(legend.image, swatch, {60, 60, 60});
    legend.swatches.push_back(swatch);
    drawText(legend.image, e.text, x + sw + 8, baseline(y), style.text_scale, style.text_color);
    if (style.horizontal) {
      x += entry_w[i] + style.column_gap_px;
    } else {
      y += cell + style.row_gap_px;
    }
  }
  return legend;
}

PixelRect paste(Image<Rgb8>& dst, const Image<Rgb8>& src, int x, int y) {
  const int x0 = std::max(0, x);
  const int y0 = std::max(0, y);
  const int x1 = std::min(dst.width(), x + src.width());
  const int y1 = std::min(dst.height(), y + src.height());
  for (int yy = y0; yy < y1; ++yy) {
    std::copy_n(&src(x0 - x, yy - y), std::max(0, x1 - x0), &dst(x0, yy));
  }
  return {x0, y0, std::max(0, x1 - x0), std::max(0, y1 - y0)};
}

std::vector<std::string> wrapText(const std::string& text, int max_width_px, double scale,
                                  int thickness) {
  std::vector<std::string> lines;
  std::string line;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    std::size_t end = text.find(' ', pos);
    if (end == std::string::npos) end = text.size();
    const std::string word = text.substr(pos, end - pos);
    const std::string candidate = line.empty() ? word : line + " " + word;
    if (!line.empty() && textSize(candidate, scale, thickness)[0] > max_width_px) {
      lines.push_back(line);
      line = word;
    } else {
      line = candidate;
    }
    pos = end + 1;
  }
  if (!line.empty() || lines.empty()) lines.push_back(line);
  return lines;
}

double textScaleFor(int width_px, int height_px) {
  const double size = std::min(static_cast<double>(width_px), 4.0 / 3.0 * height_px);
  return std::clamp(0.6 * size / 1280.0, 0.35, 1.2);
}

Image<Rgb8> addCaption(const Image<Rgb8>& image, const std::vector<std::string>& lines, bool on_top,
                       double text_scale, Rgb8 bar, Rgb8 text_color) {
  if (lines.empty()) return image;
  std::vector<std::string> wrapped_lines;
  for (const auto& l : lines) {
    for (auto& w : wrapText(l, std::max(1, image.width() - 20), text_scale)) {
      wrapped_lines.push_back(std::move(w));
    }
  }
  const std::vector<std::string>& lines_out = wrapped_lines;
  const int line_h = textSize("Ag", text_scale)[1] + 8;
  const int bar_h = static_cast<int>(lines_out.size()) * line_h + 10;
  Image<Rgb8> out(image.width(), image.height() + bar_h, bar);
  paste(out, image, 0, on_top ? bar_h : 0);
  int y = (on_top ? 0 : image.height()) + 5;
  for (const auto& line : lines_out) {
    drawText(out, line, 10, y + line_h - 8, text_scale, text_color);
    y += line_h;
  }
  return out;
}

Image<Rgb8> hconcat(const std::vector<const Image<Rgb8>*>& images, int gap_px, Rgb8 background) {
  int width = 0;
  int height = 0;
  for (const auto* im : images) {
    width += im->width();
    height = std::max(height, im->height());
  }
  if (!images.empty()) width += gap_px * static_cast<int>(images.size() - 1);
  Image<Rgb8> out(width, height, background);
  int x = 0;
  for (const auto* im : images) {
    paste(out, *im, x, 0);
    x += im->width() + gap_px;
  }
  return out;
}

Image<Rgb8> vconcat(const std::vector<const Image<Rgb8>*>& images, int gap_px, Rgb8 background) {
  int width = 0;
  int height = 0;
  for (const auto* im : images) {
    height += im->height();
    width = std::max(width, im->width());
  }
  if (!images.empty()) height += gap_px * static_cast<int>(images.size() - 1);
  Image<Rgb8> out(width, height, background);
  int y = 0;
  for (const auto* im : images) {
    paste(out, *im, 0, y);
    y += im->height() + gap_px;
  }
  return out;
}

Status writePng(const Image<Rgb8>& image, const std::filesystem::path& path) {
  if (image.empty()) return makeError("{}: image is empty", path.string());
  const cv::Mat rgb(image.height(), image.width(), CV_8UC3,
                    const_cast<Rgb8*>(image.data()));  // NOLINT: read only
  std::vector<unsigned char> bytes;
  try {
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    if (!cv::imencode(".png", bgr, bytes))
      return makeError("{}: PNG encoding failed", path.string());
  } catch (const cv::Exception& e) {
    return makeError("{}: PNG encoding failed: {}", path.string(), e.what());
  }
  return writeFileAtomically(path, [&](std::ostream& out) -> Status {
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
    if (!out) return makeError("{}: write failed", path.string());
    return {};
  });
}

}  // namespace sonomap::render
