#pragma once
// sensor_msgs/Image and sensor_msgs/PointCloud2 payloads as sonomap images and clouds, for the
// ROS bag reader and the ROS node (the same conversion either way, without ROS headers).

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "sonomap/core/error.hpp"
#include "sonomap/core/image.hpp"
#include "sonomap/core/point_cloud.hpp"

namespace sonomap::io {

/// The fields of a sensor_msgs/Image that describe its pixels.
struct RosImageView {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::string_view encoding;  ///< e.g. "16UC1", "32FC1", "rgb8"
  bool big_endian = false;
  std::uint32_t step = 0;  ///< bytes per row
  std::span<const std::uint8_t> data;
};

/// Depth in metres: 16UC1 (or mono16) in millimetres, 0 invalid; 32FC1 in metres, NaN, inf and
/// negative invalid (REP 118). Invalid pixels become 0. Errors start with `where`: another
/// encoding, big-endian data, a size beyond 8192 px a side, a step or data too short.
[[nodiscard]] Expected<Image<float>> depthFromRosImage(const RosImageView& image,
                                                       const std::string& where);

/// Color from rgb8, bgr8, rgba8, bgra8, mono8 (and 8UC3, read as OpenCV's bgr). Errors as above.
[[nodiscard]] Expected<Image<Rgb8>> colorFromRosImage(const RosImageView& image,
                                                      const std::string& where);

/// One field of a sensor_msgs/PointCloud2 (sensor_msgs/PointField).
struct RosPointField {
  std::string_view name;
  std::uint32_t offset = 0;
  std::uint8_t datatype = 0;  ///< 7 = FLOAT32, 6 = UINT32 (PointField constants)
  std::uint32_t count = 1;
};

/// The fields of a sensor_msgs/PointCloud2 that describe its points.
struct RosCloudView {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::span<const RosPointField> fields;
  bool big_endian = false;
  std::uint32_t point_step = 0;
  std::uint32_t row_step = 0;
  std::span<const std::uint8_t> data;
};

/// The points of a cloud (float32 x, y, z; non-finite points dropped) in its own frame, with
/// colors when it has an `rgb` or `rgba` field (float32 or uint32 packed 0x00RRGGBB, PCL's
/// layout). Errors start with `where`.
[[nodiscard]] Expected<PointCloud> cloudFromRosPointCloud2(const RosCloudView& cloud,
                                                           const std::string& where);

}  // namespace sonomap::io
