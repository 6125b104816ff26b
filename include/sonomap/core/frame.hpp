#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "sonomap/core/image.hpp"
#include "sonomap/core/intrinsics.hpp"
#include "sonomap/core/point_cloud.hpp"
#include "sonomap/core/transform.hpp"

namespace sonomap {

/// One sensor observation: an RGB-D image pair (organized) or an unorganized point cloud,
/// with the sensor pose T_W_S (sensor -> world) and the camera intrinsics.
struct Frame {
  std::size_t index = 0;     ///< position in the source sequence (file number for 7-Scenes)
  double timestamp_s = 0.0;  ///< sensor time; the index / 30 Hz where the dataset has none
  Image<Rgb8> color;         ///< may be empty for cloud-only frames
  Image<float> depth_m;      ///< metres along the optical axis; 0 = invalid; registered to color
  PointCloud cloud_S;        ///< for cloud sources (sensor frame); empty for RGB-D frames
  Image<std::uint8_t> categories;  ///< optional per-pixel Category ids (ground truth); 255 unknown
  Transform T_W_S = Transform::Identity();
  PinholeIntrinsics intrinsics;
  std::string source;  ///< the file(s) it came from, for error messages
};

}  // namespace sonomap
