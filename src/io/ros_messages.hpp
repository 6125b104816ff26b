#pragma once
// The ROS 1 messages a bag of an RGB-D sensor holds (sensor_msgs/Image, sensor_msgs/CameraInfo,
// tf2_msgs/TFMessage), in ROS 1's serialization: little-endian, strings and variable arrays
// prefixed by a uint32 length. Decoded and encoded here so that sonomap needs no ROS libraries.

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "sonomap/core/error.hpp"

namespace sonomap::io::detail {

/// A message type as connection records name it: its name, the md5 of its definition (the
/// layout; a different md5 is another layout) and the definition rosbag's Python reader needs.
struct RosMessageType {
  std::string_view name;
  std::string_view md5sum;
  std::string_view definition;
};
extern const RosMessageType kRosImage;
extern const RosMessageType kRosCameraInfo;
extern const RosMessageType kRosTfMessage;
/// tf/tfMessage, the name before tf2 (TUM RGB-D's bags): the layout of tf2_msgs/TFMessage.
extern const RosMessageType kRosTfMessageOld;

struct RosHeader {
  std::uint32_t seq = 0;
  std::uint64_t stamp_ns = 0;
  std::string frame_id;
};

struct RosImage {
  RosHeader header;
  std::uint32_t height = 0;
  std::uint32_t width = 0;
  std::string encoding;  ///< e.g. "16UC1", "32FC1", "rgb8", "bgr8"
  std::uint8_t is_bigendian = 0;
  std::uint32_t step = 0;              ///< bytes per row
  std::span<const std::uint8_t> data;  ///< into the decoded message's bytes
};

struct RosCameraInfo {
  RosHeader header;
  std::uint32_t height = 0;
  std::uint32_t width = 0;
  std::string distortion_model;
  std::vector<double> D;
  std::array<double, 9> K{};
  std::array<double, 9> R{};
  std::array<double, 12> P{};
};

/// geometry_msgs/TransformStamped: the pose of child_frame_id in header.frame_id.
struct RosTransform {
  RosHeader header;
  std::string child_frame_id;
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
};

/// Decoders check every length against the bytes left and that nothing is left over; `where`
/// names the message in errors.
[[nodiscard]] Expected<RosHeader> decodeRosHeader(std::span<const std::uint8_t> bytes,
                                                  const std::string& where);
[[nodiscard]] Expected<RosImage> decodeRosImage(std::span<const std::uint8_t> bytes,
                                                const std::string& where);
[[nodiscard]] Expected<RosCameraInfo> decodeRosCameraInfo(std::span<const std::uint8_t> bytes,
                                                          const std::string& where);
[[nodiscard]] Expected<std::vector<RosTransform>> decodeRosTfMessage(
    std::span<const std::uint8_t> bytes, const std::string& where);

[[nodiscard]] std::vector<std::uint8_t> encodeRosImage(const RosImage& image);
[[nodiscard]] std::vector<std::uint8_t> encodeRosCameraInfo(const RosCameraInfo& info);
[[nodiscard]] std::vector<std::uint8_t> encodeRosTfMessage(
    const std::vector<RosTransform>& transforms);

}  // namespace sonomap::io::detail
