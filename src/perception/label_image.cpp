#include "sonomap/perception/label_image.hpp"

#include <algorithm>
#include <array>
#include <fstream>
#include <iterator>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sonomap/core/atomic_file.hpp"
#include "sonomap/core/category.hpp"
#include "sonomap/core/image_header.hpp"

namespace sonomap::perception {

namespace {

Status writeEncoded(const std::filesystem::path& path, const cv::Mat& mat) {
  std::vector<unsigned char> bytes;
  try {
    if (!cv::imencode(".png", mat, bytes))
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

}  // namespace

Expected<Image<Rgb8>> readColorImage(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return makeError("{}: image file not found", path.string());
  }
  std::vector<std::uint8_t> bytes;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) return makeError("{}: cannot open for reading", path.string());
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (in.bad()) return makeError("{}: read error", path.string());
  }
  if (const auto size = imageSizeFromHeader(bytes.data(), bytes.size())) {
    const std::int64_t pixels = std::int64_t{size->width_px} * size->height_px;
    if (pixels > kMaxImagePixels) {
      return makeError("{}: image is {}x{} ({:.1f} megapixels), above the limit of {} megapixels",
                       path.string(), size->width_px, size->height_px,
                       static_cast<double>(pixels) / 1e6, kMaxImagePixels / 1'000'000);
    }
  }
  if (bytes.empty()) return makeError("{}: not an image OpenCV can decode", path.string());
  cv::Mat bgr;
  try {
    bgr = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, bytes.data()),
                       cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    return makeError("{}: cannot decode the image: {}", path.string(), e.what());
  }
  if (bgr.empty()) return makeError("{}: not an image OpenCV can decode", path.string());
  Image<Rgb8> image(bgr.cols, bgr.rows);
  cv::Mat rgb(bgr.rows, bgr.cols, CV_8UC3, image.data());
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return image;
}

Status writeLabelPng(const std::filesystem::path& path, const Image<std::uint8_t>& labels) {
  if (labels.empty()) return makeError("{}: label image is empty", path.string());
  const cv::Mat mat(labels.height(), labels.width(), CV_8UC1,
                    const_cast<std::uint8_t*>(labels.data()));  // NOLINT: read only
  return writeEncoded(path, mat);
}

Status writeColorPng(const std::filesystem::path& path, const Image<Rgb8>& image) {
  if (image.empty()) return makeError("{}: image is empty", path.string());
  const cv::Mat rgb(image.height(), image.width(), CV_8UC3,
                    const_cast<Rgb8*>(image.data()));  // NOLINT: read only
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return writeEncoded(path, bgr);
}

Image<Rgb8> colorizeCategories(const Image<std::uint8_t>& labels) {
  Image<Rgb8> out(labels.width(), labels.height());
  for (std::size_t i = 0; i < labels.size(); ++i) out[i] = categoryColor(labels[i]);
  return out;
}

Image<Rgb8> renderCategoryOverlay(const Image<Rgb8>& image, const Image<std::uint8_t>& labels,
                                  const OverlayOptions& options) {
  Image<Rgb8> out = image;
  if (labels.width() != image.width() || labels.height() != image.height()) return out;
  const float a = std::clamp(options.label_opacity, 0.0f, 1.0f);
  std::array<bool, kNumCategories + 1> present{};
  auto blend = [](std::uint8_t base, std::uint8_t over, float alpha) {
    return static_cast<std::uint8_t>(std::lround((1.0f - alpha) * base + alpha * over));
  };
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const std::uint8_t l = labels[i];
    present[l < kNumCategories ? l : kNumCategories] = true;
    // Unknown: the image at half brightness, so it reads as "no label" beside the colors.
    const Rgb8 c = categoryColor(l);
    const float alpha = l < kNumCategories ? a : 0.5f;
    out[i] = {blend(image[i].r, c.r, alpha), blend(image[i].g, c.g, alpha),
              blend(image[i].b, c.b, alpha)};
  }
  if (!options.legend) return out;

  // The legend is drawn with OpenCV on the RGB buffer (colors given as RGB, so no swap).
  cv::Mat canvas(out.height(), out.width(), CV_8UC3, out.data());
  const double scale = std::max(0.35, std::min(out.width(), out.height()) / 900.0);
  const int row = static_cast<int>(std::lround(22 * scale / 0.5));
  const int box = row - 6;
  int y = 6;
  for (int k = 0; k <= kNumCategories; ++k) {
    if (!present[static_cast<std::size_t>(k)]) continue;
    const std::uint8_t id = k < kNumCategories ? static_cast<std::uint8_t>(k) : kUnknownLabel;
    const Rgb8 c = categoryColor(id);
    const std::string text = fmt::format("{} {}", static_cast<int>(id), categoryName(id));
    int baseline = 0;
    const cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline);
    const cv::Rect background(4, y - 2, box + 10 + size.width, row);
    if (background.br().y > canvas.rows || background.br().x > canvas.cols) break;
    cv::Mat roi = canvas(background);
    roi = roi * 0.3;  // darken behind the text for contrast
    cv::rectangle(canvas, cv::Rect(6, y, box, box), cv::Scalar(c.r, c.g, c.b), cv::FILLED);
    cv::rectangle(canvas, cv::Rect(6, y, box, box), cv::Scalar(255, 255, 255), 1);
    cv::putText(canvas, text, cv::Point(6 + box + 6, y + box - 2), cv::FONT_HERSHEY_SIMPLEX, scale,
                cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    y += row;
  }
  return out;
}

}  // namespace sonomap::perception
