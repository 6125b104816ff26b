#include "sonomap/io/seven_scenes.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <system_error>

#include <fmt/format.h>

#include "file_reading.hpp"
#include "sonomap/core/transform.hpp"

namespace sonomap::io {
namespace {

constexpr std::string_view kPrefix = "frame-";
constexpr std::string_view kDepthSuffix = ".depth.png";

/// The number of a "frame-NNNNNN.depth.png" name, or -1.
long long depthFrameNumber(const std::string& name) {
  if (name.size() <= kPrefix.size() + kDepthSuffix.size() || !name.starts_with(kPrefix) ||
      !name.ends_with(kDepthSuffix)) {
    return -1;
  }
  const std::string_view digits = std::string_view(name).substr(
      kPrefix.size(), name.size() - kPrefix.size() - kDepthSuffix.size());
  if (!std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return -1;
  long long number = -1;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), number);
  return ec == std::errc() && end == digits.data() + digits.size() ? number : -1;
}

Rgb8 sampleBilinear(const Image<Rgb8>& image, double x, double y) {
  x = std::clamp(x, 0.0, image.width() - 1.0);
  y = std::clamp(y, 0.0, image.height() - 1.0);
  const int x0 = static_cast<int>(x);
  const int y0 = static_cast<int>(y);
  const int x1 = std::min(x0 + 1, image.width() - 1);
  const int y1 = std::min(y0 + 1, image.height() - 1);
  const double ax = x - x0;
  const double ay = y - y0;
  const Rgb8 a = image(x0, y0), b = image(x1, y0), c = image(x0, y1), d = image(x1, y1);
  const auto mix = [&](std::uint8_t pa, std::uint8_t pb, std::uint8_t pc, std::uint8_t pd) {
    const double top = pa + ax * (pb - pa);
    const double bottom = pc + ax * (pd - pc);
    return static_cast<std::uint8_t>(std::lround(top + ay * (bottom - top)));
  };
  return {mix(a.r, b.r, c.r, d.r), mix(a.g, b.g, c.g, d.g), mix(a.b, b.b, c.b, d.b)};
}

}  // namespace

bool looksLikeSevenScenes(const std::filesystem::path& folder) {
  std::error_code ec;
  for (std::filesystem::directory_iterator it(folder, ec), end; !ec && it != end;
       it.increment(ec)) {
    if (depthFrameNumber(it->path().filename().string()) >= 0) return true;
  }
  return false;
}

Expected<Transform> readSevenScenesPose(const std::filesystem::path& path) {
  auto matrix = detail::readMatrixText(path, 4, 4);
  if (!matrix) return matrix.error();
  return rigidTransformFromMatrix(Eigen::Matrix4d(*matrix), path.string());
}

Expected<std::unique_ptr<SevenScenesSource>> SevenScenesSource::open(
    const std::filesystem::path& folder, const SevenScenesOptions& options) {
  std::error_code ec;
  if (!std::filesystem::is_directory(folder, ec)) {
    return makeError("{}: not a directory", folder.string());
  }
  if (!(options.depth_scale_m > 0.0) || !(options.frame_rate_hz > 0.0)) {
    return makeError("{}: 7-Scenes options need positive depth_scale_m and frame_rate_hz",
                     folder.string());
  }
  const PinholeIntrinsics color_camera{
      640, 480, options.color_fx_px, options.color_fy_px, options.color_cx_px, options.color_cy_px};
  if (Status valid = color_camera.validate(folder.string() + ": 7-Scenes color camera option");
      !valid) {
    return valid.error();
  }
  if (!std::isfinite(options.color_offset_x_m)) {
    return makeError("{}: 7-Scenes option color_offset_x_m must be finite", folder.string());
  }
  std::unique_ptr<SevenScenesSource> source(new SevenScenesSource());
  source->folder_ = folder;
  source->options_ = options;
  for (std::filesystem::directory_iterator it(folder, ec), end; !ec && it != end;
       it.increment(ec)) {
    const long long number = depthFrameNumber(it->path().filename().string());
    if (number >= 0) source->frame_numbers_.push_back(static_cast<std::size_t>(number));
  }
  if (ec) {
    return makeError("{}: cannot list directory ({})", folder.string(), ec.message());
  }
  if (source->frame_numbers_.empty()) {
    return makeError("{}: no 7-Scenes frames (frame-NNNNNN.depth.png) found", folder.string());
  }
  std::sort(source->frame_numbers_.begin(), source->frame_numbers_.end());
  // Two spellings of the same number (frame-1 and frame-000001) would be ambiguous.
  if (auto dup = std::adjacent_find(source->frame_numbers_.begin(), source->frame_numbers_.end());
      dup != source->frame_numbers_.end()) {
    return makeError("{}: frame number {} appears twice (differently zero-padded names)",
                     folder.string(), *dup);
  }
  // The image size is each frame's own, set in read().
  auto intrinsics = detail::readCameraMatrixFile(folder / "camera-intrinsics.txt");
  if (!intrinsics) return intrinsics.error();
  source->intrinsics_ = *intrinsics;
  for (const std::size_t number : source->frame_numbers_) {
    for (const char* suffix : {".color.jpg", ".pose.txt"}) {
      const std::filesystem::path path = source->framePath(number, suffix);
      if (!std::filesystem::is_regular_file(path, ec)) {
        return makeError("{}: file not found (frame {} has a depth image but no {} file)",
                         path.string(), number, suffix + 1);
      }
    }
  }
  return source;
}

std::filesystem::path SevenScenesSource::framePath(std::size_t number, const char* suffix) const {
  return folder_ / fmt::format("frame-{:06d}{}", number, suffix);
}

Expected<Frame> SevenScenesSource::read(std::size_t position) const {
  if (position >= frame_numbers_.size()) {
    return makeError("{}: frame position {} is out of range (0..{})", folder_.string(), position,
                     frame_numbers_.size() - 1);
  }
  const std::size_t number = frame_numbers_[position];
  const std::filesystem::path depth_path = framePath(number, ".depth.png");
  const std::filesystem::path color_path = framePath(number, ".color.jpg");
  const std::filesystem::path pose_path = framePath(number, ".pose.txt");

  Frame frame;
  frame.index = number;
  frame.timestamp_s = static_cast<double>(number) / options_.frame_rate_hz;
  frame.source = depth_path.string();

  // 65535 is the Kinect's "no reading" saturation value in 7-Scenes.
  auto depth = detail::readDepthImage(depth_path, options_.depth_scale_m, {65535});
  if (!depth) return depth.error();
  auto color = detail::readColorImage(color_path);
  if (!color) return color.error();
  if (color->width() != depth->width() || color->height() != depth->height()) {
    return makeError("{}: color image is {}x{} but the depth image {} is {}x{}",
                     color_path.string(), color->width(), color->height(),
                     depth_path.filename().string(), depth->width(), depth->height());
  }
  auto pose = readSevenScenesPose(pose_path);
  if (!pose) return pose.error();

  frame.depth_m = std::move(*depth);
  frame.T_W_S = *pose;
  auto sized =
      detail::intrinsicsForImage(intrinsics_, frame.depth_m.width(), frame.depth_m.height(),
                                 (folder_ / "camera-intrinsics.txt").string(), depth_path);
  if (!sized) return sized.error();
  frame.intrinsics = *sized;

  if (options_.registration == ColorRegistration::kSameIndex) {
    frame.color = std::move(*color);
  } else {
    // Each depth pixel's 3-D point moved into the color camera (same orientation, offset along
    // x) and projected with the color intrinsics; pixels without depth use the parallax-free
    // limit (point at infinity). Occlusions between the two viewpoints are ignored.
    const PinholeIntrinsics& K = frame.intrinsics;
    const double ratio_x = options_.color_fx_px / K.fx_px;
    const double ratio_y = options_.color_fy_px / K.fy_px;
    frame.color = Image<Rgb8>(K.width_px, K.height_px);
    for (int v = 0; v < K.height_px; ++v) {
      const double vc = options_.color_cy_px + (v - K.cy_px) * ratio_y;
      for (int u = 0; u < K.width_px; ++u) {
        const float z = frame.depth_m(u, v);
        double uc = options_.color_cx_px + (u - K.cx_px) * ratio_x;
        if (z > 0.0f) uc -= options_.color_fx_px * options_.color_offset_x_m / z;
        frame.color(u, v) = sampleBilinear(*color, uc, vc);
      }
    }
  }
  return frame;
}

std::string SevenScenesSource::description() const {
  return fmt::format("7-Scenes folder {}, {} frames", folder_.string(), frame_numbers_.size());
}

}  // namespace sonomap::io
