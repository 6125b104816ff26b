#pragma once
// The node's side of sonomap: a mapping session fed with plain image, cloud and pose data. This
// header is C++17 with standard types only, because ROS 1's generated message headers do not
// compile as C++20 (they use std::allocator<void>::rebind, removed in C++20); the node's ROS code
// is C++17 and this class, built as C++20 against the sonomap libraries, is the bridge.

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace sonomap::ros_node {

/// The pixel payload of a sensor_msgs/Image.
struct ImageData {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::string encoding;
  bool big_endian = false;
  std::uint32_t step = 0;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
};

/// One sensor_msgs/PointField and the payload of a sensor_msgs/PointCloud2.
struct CloudField {
  std::string name;
  std::uint32_t offset = 0;
  std::uint8_t datatype = 0;
  std::uint32_t count = 1;
};
struct CloudData {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::vector<CloudField> fields;
  bool big_endian = false;
  std::uint32_t point_step = 0;
  std::uint32_t row_step = 0;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
};

/// A pinhole camera (sensor_msgs/CameraInfo's K and size).
struct CameraModel {
  int width_px = 0;
  int height_px = 0;
  double fx_px = 0, fy_px = 0, cx_px = 0, cy_px = 0;
};

/// A rigid pose: translation and unit quaternion (x, y, z, w), as geometry_msgs/Transform.
struct Pose {
  double x = 0, y = 0, z = 0;
  double qx = 0, qy = 0, qz = 0, qw = 1;
};

/// The occupied voxels of a snapshot, for the node's messages.
struct OccupiedVoxels {
  double resolution_m = 0.0;
  std::vector<float> centers_m;        ///< x, y, z per voxel (world frame)
  std::vector<std::uint8_t> rgb;       ///< r, g, b per voxel
  std::vector<std::uint8_t> material;  ///< category id, 255 unknown
  std::vector<float> confidence;
  [[nodiscard]] std::size_t size() const { return material.size(); }
};

/// Display color of each category (index = id); unknown voxels are drawn grey.
[[nodiscard]] std::vector<std::array<std::uint8_t, 3>> categoryColors();

enum class FrameResult { kAdded, kBadInput, kStopped };

class MappingCore {
 public:
  /// A session for the config `yaml` (the node's private parameters as YAML; `source` names them
  /// in errors) over the config file `base_path` if not empty, real time by default. nullptr and
  /// `error` set if the options are bad; `summary` says what the session does.
  static std::unique_ptr<MappingCore> create(const std::string& yaml, const std::string& source,
                                             const std::string& base_path, std::string* error,
                                             std::string* summary);
  ~MappingCore();

  /// One RGB-D frame. kBadInput (the frame is skipped; `message` says why), kStopped (the session
  /// failed; `message` has its first error; later frames are refused until reset()).
  FrameResult addRgbd(const ImageData& depth, const ImageData& color, const CameraModel& camera,
                      const Pose& T_W_S, double stamp_s, const std::string& source,
                      std::string* message);
  /// One point cloud in the sensor frame; `camera` (may be null) is the image it is projected
  /// into for labels.
  FrameResult addCloud(const CloudData& cloud, const CameraModel* camera, const Pose& T_W_S,
                       double stamp_s, const std::string& source, std::string* message);

  [[nodiscard]] OccupiedVoxels occupied() const;
  /// The acoustic report of the map so far as JSON; false (and `message`) while there is none.
  bool acousticsJson(std::string* json, std::string* message) const;
  /// Every output of the map so far (map.smap, exports, mesh, acoustics.json, renders,
  /// config.yaml) into `dir`, each written atomically.
  bool save(const std::string& dir, std::string* message) const;
  /// A new, empty map with the same options.
  bool reset(std::string* message);
  /// Integrates what is queued, stops the session, and writes the outputs into `dir` (if not
  /// empty). False with `message` on the run's error or a write error.
  bool finish(const std::string& dir, std::string* message);

  [[nodiscard]] double resolutionM() const;
  [[nodiscard]] std::size_t framesAdded() const;

  struct Impl;

 private:
  explicit MappingCore(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace sonomap::ros_node
