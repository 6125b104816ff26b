#include "sonomap/io/ros_image.hpp"

#include <cmath>
#include <cstring>

#include <fmt/format.h>

#include "file_reading.hpp"

namespace sonomap::io {

namespace {

/// The size checks both image kinds share: sides within kMaxFrameSidePx, a step that holds a
/// row, data that holds every row. `kind` is "depth" or "color" in the message.
Status checkImageLayout(const RosImageView& m, std::size_t bytes_per_px, const char* kind,
                        const std::string& where) {
  if (m.width == 0 || m.height == 0 || m.width > detail::kMaxFrameSidePx ||
      m.height > detail::kMaxFrameSidePx || m.step < m.width * bytes_per_px) {
    return makeError("{}: {} image is {}x{} with step {} (bad size)", where, kind, m.width,
                     m.height, m.step);
  }
  if (m.data.size() < std::size_t{m.step} * m.height) {
    return makeError("{}: {} image data has {} bytes, less than step {} x height {}", where, kind,
                     m.data.size(), m.step, m.height);
  }
  return {};
}

}  // namespace

Expected<Image<float>> depthFromRosImage(const RosImageView& m, const std::string& where) {
  const bool mm = m.encoding == "16UC1" || m.encoding == "mono16";
  if (!mm && m.encoding != "32FC1") {
    return makeError("{}: depth encoding '{}' (16UC1 in millimetres or 32FC1 in metres)", where,
                     m.encoding);
  }
  const std::size_t bytes_per_px = mm ? 2 : 4;
  if (m.big_endian) return makeError("{}: big-endian depth is not supported", where);
  if (Status s = checkImageLayout(m, bytes_per_px, "depth", where); !s) return s.error();
  Image<float> depth(static_cast<int>(m.width), static_cast<int>(m.height));
  for (std::uint32_t y = 0; y < m.height; ++y) {
    const std::uint8_t* row = m.data.data() + std::size_t{y} * m.step;
    for (std::uint32_t x = 0; x < m.width; ++x) {
      float z = 0.0f;
      if (mm) {
        std::uint16_t raw;
        std::memcpy(&raw, row + 2 * x, 2);
        z = static_cast<float>(raw) * 0.001f;
      } else {
        std::memcpy(&z, row + 4 * x, 4);
        if (!std::isfinite(z) || z < 0.0f) z = 0.0f;  // REP 118: NaN is no return, inf too far
      }
      depth(static_cast<int>(x), static_cast<int>(y)) = z;
    }
  }
  return depth;
}

Expected<Image<Rgb8>> colorFromRosImage(const RosImageView& m, const std::string& where) {
  struct Layout {
    const char* name;
    int channels, r, g, b;
  };
  static constexpr Layout kLayouts[] = {{"rgb8", 3, 0, 1, 2},  {"bgr8", 3, 2, 1, 0},
                                        {"rgba8", 4, 0, 1, 2}, {"bgra8", 4, 2, 1, 0},
                                        {"mono8", 1, 0, 0, 0}, {"8UC3", 3, 2, 1, 0}};
  const Layout* layout = nullptr;
  for (const Layout& l : kLayouts) {
    if (m.encoding == l.name) layout = &l;
  }
  if (layout == nullptr) {
    return makeError("{}: color encoding '{}' (rgb8, bgr8, rgba8, bgra8, mono8)", where,
                     m.encoding);
  }
  const auto channels = static_cast<std::uint32_t>(layout->channels);
  if (Status s = checkImageLayout(m, channels, "color", where); !s) return s.error();
  Image<Rgb8> color(static_cast<int>(m.width), static_cast<int>(m.height));
  for (std::uint32_t y = 0; y < m.height; ++y) {
    const std::uint8_t* row = m.data.data() + std::size_t{y} * m.step;
    for (std::uint32_t x = 0; x < m.width; ++x) {
      const std::uint8_t* p = row + x * channels;
      color(static_cast<int>(x), static_cast<int>(y)) = {p[layout->r], p[layout->g], p[layout->b]};
    }
  }
  return color;
}

namespace {

constexpr std::uint8_t kFloat32 = 7;
constexpr std::uint8_t kUint32 = 6;

const RosPointField* findField(const RosCloudView& c, std::string_view name) {
  for (const RosPointField& f : c.fields) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

}  // namespace

Expected<PointCloud> cloudFromRosPointCloud2(const RosCloudView& c, const std::string& where) {
  if (c.big_endian) return makeError("{}: big-endian point clouds are not supported", where);
  const RosPointField* axes[3] = {findField(c, "x"), findField(c, "y"), findField(c, "z")};
  for (int k = 0; k < 3; ++k) {
    if (axes[k] == nullptr || axes[k]->datatype != kFloat32) {
      return makeError("{}: the cloud needs float32 fields x, y and z", where);
    }
  }
  const RosPointField* rgb = findField(c, "rgb");
  if (rgb == nullptr) rgb = findField(c, "rgba");
  if (rgb != nullptr && rgb->datatype != kFloat32 && rgb->datatype != kUint32) {
    return makeError("{}: field {} must be float32 or uint32 (packed 0x00RRGGBB)", where,
                     rgb->name);
  }
  const std::uint64_t points = std::uint64_t{c.width} * c.height;
  if (c.point_step == 0 || c.row_step < std::uint64_t{c.width} * c.point_step ||
      c.data.size() < std::uint64_t{c.row_step} * c.height) {
    return makeError(
        "{}: cloud of {}x{} points, point_step {}, row_step {} does not fit its {} "
        "bytes",
        where, c.width, c.height, c.point_step, c.row_step, c.data.size());
  }
  for (const RosPointField* f : {axes[0], axes[1], axes[2], rgb}) {
    if (f != nullptr && f->offset + 4 > c.point_step) {
      return makeError("{}: field {} at offset {} lies outside the {}-byte point", where, f->name,
                       f->offset, c.point_step);
    }
  }
  PointCloud cloud;
  cloud.points.reserve(points);
  if (rgb != nullptr) cloud.colors.reserve(points);
  for (std::uint32_t row = 0; row < c.height; ++row) {
    for (std::uint32_t col = 0; col < c.width; ++col) {
      const std::uint8_t* p =
          c.data.data() + std::size_t{row} * c.row_step + std::size_t{col} * c.point_step;
      Eigen::Vector3f xyz;
      for (int k = 0; k < 3; ++k) std::memcpy(&xyz[k], p + axes[k]->offset, 4);
      if (!xyz.allFinite()) continue;
      cloud.points.push_back(xyz);
      if (rgb != nullptr) {
        std::uint32_t packed;
        std::memcpy(&packed, p + rgb->offset, 4);
        cloud.colors.push_back({static_cast<std::uint8_t>(packed >> 16),
                                static_cast<std::uint8_t>(packed >> 8),
                                static_cast<std::uint8_t>(packed)});
      }
    }
  }
  return cloud;
}

}  // namespace sonomap::io
