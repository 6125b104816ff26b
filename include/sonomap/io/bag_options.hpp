#pragma once
// What to read from a ROS bag (io/rosbag.hpp); apart so that openDataset can take it.

#include <string>

namespace sonomap::io {

/// Which topics and TF frames make the frames; the defaults are the topic names of the TUM RGB-D
/// benchmark's bags (and of openni_launch).
struct BagOptions {
  std::string depth_topic = "/camera/depth/image";  ///< sensor_msgs/Image, 16UC1 (mm) or 32FC1 (m)
  std::string color_topic = "/camera/rgb/image_color";        ///< rgb8, bgr8, rgba8, bgra8, mono8
  std::string camera_info_topic = "/camera/rgb/camera_info";  ///< K of the depth images
  /// The TF frame poses are expressed in; empty: the root of the sensor frame's TF tree.
  std::string world_frame;
  /// The TF frame of the depth images; empty: their header.frame_id.
  std::string sensor_frame;
  double max_association_dt_s = 0.02;  ///< a depth image takes the nearest color image within this
  double max_pose_gap_s = 0.1;  ///< TF samples bracketing a depth stamp may be at most this apart
};

}  // namespace sonomap::io
