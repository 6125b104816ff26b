#pragma once
// The map as ROS messages: occupied voxels as a sensor_msgs/PointCloud2 (x, y, z, rgb, material,
// confidence) and as a visualization_msgs/MarkerArray of cube lists for rviz.

#include <string>

#include <ros/time.h>
#include <sensor_msgs/PointCloud2.h>
#include <visualization_msgs/MarkerArray.h>

#include "mapping_core.hpp"

namespace sonomap::ros_node {

/// Voxel centres in the world frame `frame_id`: float32 x, y, z; float32 rgb (PCL's packed
/// 0x00RRGGBB, as rviz reads it); float32 confidence (the share of the voxel's labels its material
/// has); uint8 material (category id, 255 unknown). One point per occupied voxel.
[[nodiscard]] sensor_msgs::PointCloud2 occupiedVoxelCloud(const OccupiedVoxels& voxels,
                                                          const std::string& frame_id,
                                                          const ros::Time& stamp);

enum class MarkerColoring { kMaterial, kColor };

/// Cube lists of the occupied voxels, edge = the resolution: by material, one marker per category
/// (namespace "material", id = category id, 8 for unknown; a category without voxels is
/// deleted) in its display color; by color, one marker (namespace "color") with each voxel's mean
/// color.
[[nodiscard]] visualization_msgs::MarkerArray occupiedVoxelMarkers(const OccupiedVoxels& voxels,
                                                                   const std::string& frame_id,
                                                                   const ros::Time& stamp,
                                                                   MarkerColoring coloring);

}  // namespace sonomap::ros_node
