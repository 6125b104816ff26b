#include "file_reading.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <system_error>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace sonomap::io::detail {

Expected<std::vector<std::uint8_t>> readFileBytes(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return makeError("{}: file not found", path.string());
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return makeError("{}: cannot open for reading", path.string());
  }
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
  if (in.bad()) {
    return makeError("{}: read error", path.string());
  }
  return bytes;
}

std::vector<std::string_view> splitBlanks(std::string_view line) {
  std::vector<std::string_view> tokens;
  std::size_t i = 0;
  const auto blank = [](char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
  };
  while (i < line.size()) {
    while (i < line.size() && blank(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !blank(line[i])) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
  return tokens;
}

bool parseDouble(std::string_view token, double& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);  // from_chars rejects '+'
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  return ec == std::errc() && end == token.data() + token.size() && std::isfinite(value);
}

Expected<Eigen::MatrixXd> readMatrixText(const std::filesystem::path& path, int rows, int cols) {
  auto bytes = readFileBytes(path);
  if (!bytes) return bytes.error();
  const std::string_view text(reinterpret_cast<const char*>(bytes->data()), bytes->size());
  return parseMatrixText(text, path.string(), rows, cols);
}

Expected<Eigen::MatrixXd> parseMatrixText(std::string_view text, const std::string& source,
                                          int rows, int cols) {
  text = withoutBom(text);
  if (text.empty())
    return makeError("{}: file is empty (expected a {}x{} matrix)", source, rows, cols);
  Eigen::MatrixXd matrix(rows, cols);
  int row = 0;
  std::size_t line_number = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_number;
    const auto tokens = splitBlanks(line);
    if (tokens.empty()) continue;
    if (row == rows) {
      return makeError("{}: line {}: unexpected extra content (a {}x{} matrix has {} rows)", source,
                       line_number, rows, cols, rows);
    }
    if (static_cast<int>(tokens.size()) != cols) {
      return makeError("{}: line {}: expected {} numbers, found {}", source, line_number, cols,
                       tokens.size());
    }
    for (int c = 0; c < cols; ++c) {
      double value = 0.0;
      if (!parseDouble(tokens[c], value)) {
        return makeError("{}: line {}: '{}' is not a finite number", source, line_number,
                         std::string(tokens[c]));
      }
      matrix(row, c) = value;
    }
    ++row;
  }
  if (row < rows) {
    return makeError("{}: line {}: file ends after {} of {} matrix rows (truncated?)", source,
                     line_number, row, rows);
  }
  return matrix;
}

namespace {

/// Real cameras have focal lengths of tens to thousands of pixels; below 1 px or above 1e5 px the
/// file holds something else (a K in metres or millimetres, a typo).
constexpr double kMinFocalPx = 1.0;
constexpr double kMaxFocalPx = 100000.0;

Status checkFocalRange(const PinholeIntrinsics& K, const std::string& source) {
  if (K.fx_px >= kMinFocalPx && K.fx_px <= kMaxFocalPx && K.fy_px >= kMinFocalPx &&
      K.fy_px <= kMaxFocalPx) {
    return {};
  }
  return makeError("{}: focal lengths must be in [{}, {}] px (fx={}, fy={}, cx={}, cy={})", source,
                   kMinFocalPx, kMaxFocalPx, K.fx_px, K.fy_px, K.cx_px, K.cy_px);
}

}  // namespace

Expected<PinholeIntrinsics> readIntrinsicsFile(const std::filesystem::path& path, int width_px,
                                               int height_px) {
  auto bytes = readFileBytes(path);
  if (!bytes) return bytes.error();
  const std::string_view text(reinterpret_cast<const char*>(bytes->data()), bytes->size());
  return parseIntrinsicsText(text, path.string(), width_px, height_px);
}

Expected<PinholeIntrinsics> parseIntrinsicsText(std::string_view text, const std::string& source,
                                                int width_px, int height_px) {
  auto K = parseMatrixText(text, source, 3, 3);
  if (!K) return K.error();
  const Eigen::MatrixXd& k = *K;
  if (std::abs(k(0, 1)) > 1e-9 || std::abs(k(1, 0)) > 1e-9 || std::abs(k(2, 0)) > 1e-9 ||
      std::abs(k(2, 1)) > 1e-9 || std::abs(k(2, 2) - 1.0) > 1e-9) {
    return makeError("{}: not a pinhole camera matrix (expected 'fx 0 cx / 0 fy cy / 0 0 1')",
                     source);
  }
  PinholeIntrinsics intrinsics{width_px, height_px, k(0, 0), k(1, 1), k(0, 2), k(1, 2)};
  if (Status valid = intrinsics.validate(source); !valid) return valid.error();
  if (Status focal = checkFocalRange(intrinsics, source); !focal) return focal.error();
  return intrinsics;
}

Expected<PinholeIntrinsics> readCameraMatrixFile(const std::filesystem::path& path) {
  auto bytes = readFileBytes(path);
  if (!bytes) return bytes.error();
  const std::string_view text(reinterpret_cast<const char*>(bytes->data()), bytes->size());
  return parseCameraMatrixText(text, path.string());
}

Expected<PinholeIntrinsics> parseCameraMatrixText(std::string_view text,
                                                  const std::string& source) {
  auto K = parseMatrixText(text, source, 3, 3);
  if (!K) return K.error();
  const Eigen::MatrixXd& k = *K;
  if (std::abs(k(0, 1)) > 1e-9 || std::abs(k(1, 0)) > 1e-9 || std::abs(k(2, 0)) > 1e-9 ||
      std::abs(k(2, 1)) > 1e-9 || std::abs(k(2, 2) - 1.0) > 1e-9) {
    return makeError("{}: not a pinhole camera matrix (expected 'fx 0 cx / 0 fy cy / 0 0 1')",
                     source);
  }
  // The size comes later, from the images; the rest is checked now, as validate() would.
  const PinholeIntrinsics intrinsics{0, 0, k(0, 0), k(1, 1), k(0, 2), k(1, 2)};
  if (!(intrinsics.fx_px > 0.0) || !(intrinsics.fy_px > 0.0)) {
    return makeError("{}: focal lengths must be finite and positive (fx={}, fy={}, cx={}, cy={})",
                     source, intrinsics.fx_px, intrinsics.fy_px, intrinsics.cx_px,
                     intrinsics.cy_px);
  }
  if (Status focal = checkFocalRange(intrinsics, source); !focal) return focal.error();
  return intrinsics;
}

Expected<PinholeIntrinsics> intrinsicsForImage(const PinholeIntrinsics& K, int width_px,
                                               int height_px, const std::string& intrinsics_source,
                                               const std::filesystem::path& image_path) {
  PinholeIntrinsics sized = K;
  sized.width_px = width_px;
  sized.height_px = height_px;
  if (Status valid = sized.validate(intrinsics_source); !valid) return valid.error();
  if (Status focal = checkFocalRange(sized, intrinsics_source); !focal) return focal.error();
  if (!(sized.cx_px >= 0.0 && sized.cx_px < width_px && sized.cy_px >= 0.0 &&
        sized.cy_px < height_px)) {
    return makeError(
        "{}: principal point ({}, {}) is outside the {}x{} image {} (the K is for another image "
        "size? camera-intrinsics.txt must hold the K for {}x{} images)",
        intrinsics_source, sized.cx_px, sized.cy_px, width_px, height_px, image_path.string(),
        width_px, height_px);
  }
  // Inside but far from the centre: typically a 640x480 K on 320x240 images (cx 318 is inside
  // 320 columns). Real principal points are within a few percent of the centre.
  if (std::abs(sized.cx_px - 0.5 * width_px) > 0.25 * width_px ||
      std::abs(sized.cy_px - 0.5 * height_px) > 0.25 * height_px) {
    return makeError(
        "{}: principal point ({}, {}) is far from the centre of the {}x{} image {} (K: fx={}, "
        "fy={}, cx={}, cy={}; expected |cx - {}| <= {} and |cy - {}| <= {}): the K probably "
        "belongs to another image size; camera-intrinsics.txt must hold the K for {}x{} images",
        intrinsics_source, sized.cx_px, sized.cy_px, width_px, height_px, image_path.string(),
        sized.fx_px, sized.fy_px, sized.cx_px, sized.cy_px, 0.5 * width_px, 0.25 * width_px,
        0.5 * height_px, 0.25 * height_px, width_px, height_px);
  }
  return sized;
}

Expected<PngSize> readPngSize(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return makeError("{}: file not found", path.string());
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return makeError("{}: cannot open for reading", path.string());
  // Signature (8 bytes), IHDR length (4), "IHDR" (4), width (4, big-endian), height (4).
  std::uint8_t header[24] = {};
  in.read(reinterpret_cast<char*>(header), sizeof header);
  const std::streamsize got = in.gcount();
  static constexpr std::uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  if (got < 8 || !std::equal(header, header + 8, kPngSignature)) {
    return makeError("{}: not a PNG file", path.string());
  }
  if (got < 24 || header[12] != 'I' || header[13] != 'H' || header[14] != 'D' ||
      header[15] != 'R') {
    return makeError("{}: PNG header is truncated or corrupt (no IHDR chunk)", path.string());
  }
  const auto be32 = [&](int at) {
    return (std::uint32_t{header[at]} << 24) | (std::uint32_t{header[at + 1]} << 16) |
           (std::uint32_t{header[at + 2]} << 8) | std::uint32_t{header[at + 3]};
  };
  const std::uint32_t width = be32(16);
  const std::uint32_t height = be32(20);
  // PNG limits both to 2^31 - 1; 0 is invalid.
  if (width == 0 || height == 0 || width > 0x7FFFFFFFu || height > 0x7FFFFFFFu) {
    return makeError("{}: PNG header has an invalid size {}x{}", path.string(), width, height);
  }
  return PngSize{static_cast<int>(width), static_cast<int>(height)};
}

Status checkImageHeaderSize(const std::vector<std::uint8_t>& bytes,
                            const std::filesystem::path& path, int max_side_px) {
  const auto size = imageSizeFromHeader(bytes.data(), bytes.size());
  if (!size) return {};
  const std::int64_t pixels = std::int64_t{size->width_px} * size->height_px;
  if (pixels > kMaxImagePixels) {
    return makeError("{}: image is {}x{} ({:.1f} megapixels), above the limit of {} megapixels",
                     path.string(), size->width_px, size->height_px,
                     static_cast<double>(pixels) / 1e6, kMaxImagePixels / 1'000'000);
  }
  if (max_side_px > 0 && (size->width_px > max_side_px || size->height_px > max_side_px)) {
    return makeError(
        "{}: image is {}x{}, above the limit of {} pixels on a side for depth and color frames",
        path.string(), size->width_px, size->height_px, max_side_px);
  }
  return {};
}

Expected<Image<Rgb8>> readColorImage(const std::filesystem::path& path) {
  auto bytes = readFileBytes(path);
  if (!bytes) return bytes.error();
  const std::vector<std::uint8_t>& b = *bytes;
  if (b.empty()) {
    return makeError("{}: file is empty", path.string());
  }
  if (Status s = checkImageHeaderSize(b, path, kMaxFrameSidePx); !s) return s.error();
  if (b.size() >= 2 && b[0] == 0xFF && b[1] == 0xD8) {
    // JPEG: the end-of-image marker FF D9 must be near the end (trailing padding or metadata is
    // tolerated). Entropy-coded data never holds FF D9 (FF is stuffed), so a truncated file has
    // none in its tail.
    const std::size_t tail = std::min<std::size_t>(b.size(), 4096);
    bool has_eoi = false;
    for (std::size_t k = b.size() - tail; k + 1 < b.size(); ++k) {
      if (b[k] == 0xFF && b[k + 1] == 0xD9) {
        has_eoi = true;
        break;
      }
    }
    if (!has_eoi) {
      return makeError("{}: truncated JPEG (no end-of-image marker after {} bytes)", path.string(),
                       b.size());
    }
  }
  cv::Mat decoded;
  try {
    decoded = cv::imdecode(
        cv::Mat(1, static_cast<int>(b.size()), CV_8UC1, const_cast<std::uint8_t*>(b.data())),
        cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    return makeError("{}: cannot decode image ({})", path.string(), e.what());
  }
  if (decoded.empty()) {
    return makeError("{}: cannot decode image ({} bytes; corrupt or not an image)", path.string(),
                     b.size());
  }
  if (decoded.type() != CV_8UC3) {
    return makeError("{}: unsupported pixel format (expected 8-bit color)", path.string());
  }
  Image<Rgb8> image(decoded.cols, decoded.rows);
  for (int y = 0; y < decoded.rows; ++y) {
    const cv::Vec3b* row = decoded.ptr<cv::Vec3b>(y);
    for (int x = 0; x < decoded.cols; ++x) {
      image(x, y) = Rgb8{row[x][2], row[x][1], row[x][0]};  // OpenCV decodes to BGR
    }
  }
  return image;
}

namespace {

/// Bits per channel of an OpenCV depth code, for messages.
int bitsOf(int cv_depth) {
  switch (cv_depth) {
    case CV_8U:
    case CV_8S:
      return 8;
    case CV_16U:
    case CV_16S:
      return 16;
    case CV_64F:
      return 64;
    default:
      return 32;
  }
}

/// Reads and decodes a PNG as stored (cv::IMREAD_UNCHANGED). `kind` ("depth", "label") names it
/// in messages and `expected` says which PNG is wanted; `max_side_px` as checkImageHeaderSize.
Expected<cv::Mat> readPngUnchanged(const std::filesystem::path& path, const char* kind,
                                   const char* expected, int max_side_px) {
  auto bytes = readFileBytes(path);
  if (!bytes) return bytes.error();
  const std::vector<std::uint8_t>& b = *bytes;
  static constexpr std::uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  if (b.size() < 8 || !std::equal(b.begin(), b.begin() + 8, kPngSignature)) {
    return makeError("{}: not a PNG file ({} bytes; {} must be a {} PNG)", path.string(), b.size(),
                     kind, expected);
  }
  if (Status s = checkImageHeaderSize(b, path, max_side_px); !s) return s.error();
  cv::Mat decoded;
  try {
    decoded = cv::imdecode(
        cv::Mat(1, static_cast<int>(b.size()), CV_8UC1, const_cast<std::uint8_t*>(b.data())),
        cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return makeError("{}: cannot decode {} PNG ({})", path.string(), kind, e.what());
  }
  if (decoded.empty()) {
    return makeError("{}: cannot decode {} PNG ({} bytes; truncated or corrupt)", path.string(),
                     kind, b.size());
  }
  return decoded;
}

}  // namespace

Expected<Image<std::uint8_t>> readLabelImage(const std::filesystem::path& path) {
  auto decoded = readPngUnchanged(path, "label", "single-channel 8-bit", 0);
  if (!decoded) return decoded.error();
  const cv::Mat& m = *decoded;
  if (m.type() != CV_8UC1) {
    return makeError(
        "{}: label PNG must be single-channel 8-bit (category ids), got {} channel(s) of {} bits",
        path.string(), m.channels(), bitsOf(m.depth()));
  }
  Image<std::uint8_t> labels(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y) {
    const std::uint8_t* row = m.ptr<std::uint8_t>(y);
    std::copy(row, row + m.cols, labels.data() + static_cast<std::size_t>(y) * m.cols);
  }
  return labels;
}

Expected<Image<float>> readDepthImage(const std::filesystem::path& path, double metres_per_unit,
                                      const std::vector<std::uint16_t>& invalid_raw) {
  auto png = readPngUnchanged(path, "depth", "16-bit", kMaxFrameSidePx);
  if (!png) return png.error();
  const cv::Mat& decoded = *png;
  if (decoded.type() != CV_16UC1) {
    return makeError("{}: depth PNG must be single-channel 16-bit, got {} channel(s) of {} bits",
                     path.string(), decoded.channels(), bitsOf(decoded.depth()));
  }
  Image<float> depth(decoded.cols, decoded.rows);
  for (int y = 0; y < decoded.rows; ++y) {
    const std::uint16_t* row = decoded.ptr<std::uint16_t>(y);
    for (int x = 0; x < decoded.cols; ++x) {
      const std::uint16_t raw = row[x];
      const bool invalid =
          raw == 0 || std::find(invalid_raw.begin(), invalid_raw.end(), raw) != invalid_raw.end();
      depth(x, y) = invalid ? 0.0f : static_cast<float>(raw * metres_per_unit);
    }
  }
  return depth;
}

}  // namespace sonomap::io::detail
