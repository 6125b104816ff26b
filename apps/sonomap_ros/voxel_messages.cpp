#include "voxel_messages.hpp"

#include <cstring>

namespace sonomap::ros_node {
namespace {

sensor_msgs::PointField field(const char* name, std::uint32_t offset, std::uint8_t datatype) {
  sensor_msgs::PointField f;
  f.name = name;
  f.offset = offset;
  f.datatype = datatype;
  f.count = 1;
  return f;
}

std_msgs::ColorRGBA rgba(const std::uint8_t* c) {
  std_msgs::ColorRGBA out;
  out.r = static_cast<float>(c[0]) / 255.0f;
  out.g = static_cast<float>(c[1]) / 255.0f;
  out.b = static_cast<float>(c[2]) / 255.0f;
  out.a = 1.0f;
  return out;
}

geometry_msgs::Point pointOf(const OccupiedVoxels& v, std::size_t i) {
  geometry_msgs::Point out;
  out.x = v.centers_m[3 * i];
  out.y = v.centers_m[3 * i + 1];
  out.z = v.centers_m[3 * i + 2];
  return out;
}

visualization_msgs::Marker cubeList(const OccupiedVoxels& v, const std::string& frame_id,
                                    const ros::Time& stamp, const char* ns, int id) {
  visualization_msgs::Marker m;
  m.header.frame_id = frame_id;
  m.header.stamp = stamp;
  m.ns = ns;
  m.id = id;
  m.type = visualization_msgs::Marker::CUBE_LIST;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = m.scale.y = m.scale.z = v.resolution_m;
  m.color.a = 1.0f;
  return m;
}

}  // namespace

sensor_msgs::PointCloud2 occupiedVoxelCloud(const OccupiedVoxels& v, const std::string& frame_id,
                                            const ros::Time& stamp) {
  // x y z rgb confidence (float32 each), material (uint8), 3 bytes of padding.
  constexpr std::uint32_t kStep = 24;
  sensor_msgs::PointCloud2 cloud;
  cloud.header.frame_id = frame_id;
  cloud.header.stamp = stamp;
  cloud.height = 1;
  cloud.width = static_cast<std::uint32_t>(v.size());
  cloud.fields = {field("x", 0, sensor_msgs::PointField::FLOAT32),
                  field("y", 4, sensor_msgs::PointField::FLOAT32),
                  field("z", 8, sensor_msgs::PointField::FLOAT32),
                  field("rgb", 12, sensor_msgs::PointField::FLOAT32),
                  field("confidence", 16, sensor_msgs::PointField::FLOAT32),
                  field("material", 20, sensor_msgs::PointField::UINT8)};
  cloud.is_bigendian = false;
  cloud.point_step = kStep;
  cloud.row_step = cloud.width * kStep;
  cloud.is_dense = true;
  cloud.data.assign(v.size() * kStep, 0);
  std::uint8_t* out = cloud.data.data();
  for (std::size_t i = 0; i < v.size(); ++i, out += kStep) {
    const std::uint8_t* c = &v.rgb[3 * i];
    const std::uint32_t packed = (std::uint32_t{c[0]} << 16) | (std::uint32_t{c[1]} << 8) | c[2];
    std::memcpy(out, &v.centers_m[3 * i], 12);
    std::memcpy(out + 12, &packed, 4);
    std::memcpy(out + 16, &v.confidence[i], 4);
    out[20] = v.material[i];
  }
  return cloud;
}

visualization_msgs::MarkerArray occupiedVoxelMarkers(const OccupiedVoxels& v,
                                                     const std::string& frame_id,
                                                     const ros::Time& stamp,
                                                     MarkerColoring coloring) {
  visualization_msgs::MarkerArray array;
  if (coloring == MarkerColoring::kColor) {
    auto m = cubeList(v, frame_id, stamp, "color", 0);
    for (std::size_t i = 0; i < v.size(); ++i) {
      m.points.push_back(pointOf(v, i));
      m.colors.push_back(rgba(&v.rgb[3 * i]));
    }
    if (m.points.empty()) m.action = visualization_msgs::Marker::DELETE;
    array.markers.push_back(std::move(m));
    return array;
  }
  const auto palette = categoryColors();
  const std::array<std::uint8_t, 3> grey = {128, 128, 128};  // unknown: visible in rviz
  const int categories = static_cast<int>(palette.size());
  std::vector<visualization_msgs::Marker> markers;
  for (int id = 0; id <= categories; ++id) {
    auto m = cubeList(v, frame_id, stamp, "material", id);
    m.color = rgba(id < categories ? palette[static_cast<std::size_t>(id)].data() : grey.data());
    markers.push_back(std::move(m));
  }
  for (std::size_t i = 0; i < v.size(); ++i) {
    const int id = v.material[i] < categories ? v.material[i] : categories;
    markers[static_cast<std::size_t>(id)].points.push_back(pointOf(v, i));
  }
  for (auto& m : markers) {
    // rviz rejects an empty cube list; deleting also clears one shown before a reset.
    if (m.points.empty()) m.action = visualization_msgs::Marker::DELETE;
    array.markers.push_back(std::move(m));
  }
  return array;
}

}  // namespace sonomap::ros_node
