// sonomap_ros: a mapping session as a ROS 1 node (docs/ros.md). It takes depth + color +
// camera_info (synchronized) or a PointCloud2, the sensor pose from TF, and publishes the occupied
// voxels (MarkerArray, PointCloud2), the acoustic report (latched JSON) and its own counts;
// services save every output into a folder and reset the map. C++17: ROS 1's message headers do
// not compile as C++20, so sonomap is reached through mapping_core.hpp.

#include <cstdio>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>

#include <message_filters/subscriber.h>
#include <message_filters/sync_policies/approximate_time.h>
#include <message_filters/sync_policies/exact_time.h>
#include <message_filters/synchronizer.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>
#include <tf2/exceptions.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/MarkerArray.h>
#include <nlohmann/json.hpp>

#include "mapping_core.hpp"
#include "ros_params.hpp"
#include "voxel_messages.hpp"

namespace sonomap::ros_node {
namespace {

using sensor_msgs::CameraInfo;
using sensor_msgs::Image;

/// Node parameters beside the map options (docs/ros.md).
struct NodeParams {
  std::string world_frame = "world";
  std::string sensor_frame;  ///< empty: the images' (or cloud's) header.frame_id
  std::string output_dir = "sonomap_ros";
  bool save_on_exit = true;
  bool input_cloud = false;          ///< subscribe to `cloud` instead of the RGB-D topics
  std::string sync = "approximate";  ///< "approximate" (within sync_slop_s) or "exact" stamps
  double sync_slop_s = 0.02;
  int queue_size = 10;
  double tf_timeout_s = 0.1;
  double publish_period_s = 1.0;          ///< markers and voxel cloud; <= 0: never
  double acoustics_period_s = 10.0;       ///< the acoustic report; <= 0: never
  std::string marker_color = "material";  ///< or "color"
};

ImageData dataOf(const Image& m) {
  return {m.width, m.height, m.encoding, m.is_bigendian != 0, m.step, m.data.data(), m.data.size()};
}

CameraModel cameraOf(const CameraInfo& info) {
  return {static_cast<int>(info.width),
          static_cast<int>(info.height),
          info.K[0],
          info.K[4],
          info.K[2],
          info.K[5]};
}

class SonomapNode {
 public:
  SonomapNode(ros::NodeHandle nh, ros::NodeHandle pnh)
      : nh_(nh), pnh_(pnh), tf_listener_(tf_buffer_) {}

  /// Reads the parameters, makes the session, subscribes and advertises; false on bad options.
  bool start(std::string* error) {
    readNodeParams();
    if (params_.marker_color != "material" && params_.marker_color != "color") {
      *error =
          pnh_.getNamespace() + "/marker_color: '" + params_.marker_color + "' (material or color)";
      return false;
    }
    if (params_.sync != "approximate" && params_.sync != "exact") {
      *error = pnh_.getNamespace() + "/sync: '" + params_.sync + "' (approximate or exact)";
      return false;
    }
    std::string config_path;
    pnh_.getParam("config", config_path);
    XmlRpc::XmlRpcValue params;
    pnh_.getParam("", params);
    std::string summary;
    core_ = MappingCore::create(configSectionsAsYaml(params),
                                "ROS parameters of " + pnh_.getNamespace(), config_path, error,
                                &summary);
    if (!core_) return false;

    markers_pub_ = pnh_.advertise<visualization_msgs::MarkerArray>("markers", 1);
    voxels_pub_ = pnh_.advertise<sensor_msgs::PointCloud2>("voxels", 1);
    acoustics_pub_ = pnh_.advertise<std_msgs::String>("acoustics", 1, /*latch=*/true);
    status_pub_ = pnh_.advertise<std_msgs::String>("status", 10, /*latch=*/true);
    save_srv_ = pnh_.advertiseService("save", &SonomapNode::onSave, this);
    reset_srv_ = pnh_.advertiseService("reset", &SonomapNode::onReset, this);
    const auto q = static_cast<std::uint32_t>(params_.queue_size);
    if (params_.input_cloud) {
      cloud_sub_ = nh_.subscribe("cloud", q, &SonomapNode::onCloud, this);
      info_only_sub_ = nh_.subscribe("camera/rgb/camera_info", 1, &SonomapNode::onInfo, this);
    } else {
      depth_sub_.subscribe(nh_, "camera/depth/image", q);
      color_sub_.subscribe(nh_, "camera/rgb/image_color", q);
      info_sub_.subscribe(nh_, "camera/rgb/camera_info", q);
      if (params_.sync == "exact") {
        exact_ = std::make_unique<message_filters::Synchronizer<ExactPolicy>>(
            ExactPolicy(params_.queue_size), depth_sub_, color_sub_, info_sub_);
        exact_->registerCallback(&SonomapNode::onRgbd, this);
      } else {
        ApproximatePolicy policy(params_.queue_size);
        policy.setMaxIntervalDuration(ros::Duration(params_.sync_slop_s));
        approximate_ = std::make_unique<message_filters::Synchronizer<ApproximatePolicy>>(
            static_cast<const ApproximatePolicy&>(policy), depth_sub_, color_sub_, info_sub_);
        approximate_->registerCallback(&SonomapNode::onRgbd, this);
      }
    }
    if (params_.publish_period_s > 0) {
      publish_timer_ = nh_.createWallTimer(ros::WallDuration(params_.publish_period_s),
                                           &SonomapNode::onPublish, this);
    }
    if (params_.acoustics_period_s > 0) {
      acoustics_timer_ = nh_.createWallTimer(ros::WallDuration(params_.acoustics_period_s),
                                             &SonomapNode::onAcoustics, this);
    }
    publishStatus();
    ROS_INFO("sonomap: %s; poses of the sensor in '%s'; outputs to %s", summary.c_str(),
             params_.world_frame.c_str(), params_.output_dir.c_str());
    return true;
  }

  /// After the spinner stopped: integrates what is queued and writes the outputs.
  int finish() {
    std::string message;
    const bool ok = core_->finish(params_.save_on_exit ? params_.output_dir : "", &message);
    std::fprintf(stderr, "sonomap_ros: %s%s\n", ok ? "" : "error: ", message.c_str());
    return ok ? 0 : 1;
  }

 private:
  using ExactPolicy = message_filters::sync_policies::ExactTime<Image, Image, CameraInfo>;
  using ApproximatePolicy =
      message_filters::sync_policies::ApproximateTime<Image, Image, CameraInfo>;

  void readNodeParams() {
    pnh_.param("world_frame", params_.world_frame, params_.world_frame);
    pnh_.param("sensor_frame", params_.sensor_frame, params_.sensor_frame);
    pnh_.param("output_dir", params_.output_dir, params_.output_dir);
    pnh_.param("save_on_exit", params_.save_on_exit, params_.save_on_exit);
    pnh_.param("input_cloud", params_.input_cloud, params_.input_cloud);
    pnh_.param("sync", params_.sync, params_.sync);
    pnh_.param("sync_slop_s", params_.sync_slop_s, params_.sync_slop_s);
    pnh_.param("queue_size", params_.queue_size, params_.queue_size);
    pnh_.param("tf_timeout_s", params_.tf_timeout_s, params_.tf_timeout_s);
    pnh_.param("publish_period_s", params_.publish_period_s, params_.publish_period_s);
    pnh_.param("acoustics_period_s", params_.acoustics_period_s, params_.acoustics_period_s);
    pnh_.param("marker_color", params_.marker_color, params_.marker_color);
    if (params_.queue_size < 1) params_.queue_size = 1;
  }

  std::optional<Pose> poseAt(const std::string& header_frame, const ros::Time& stamp) {
    const std::string& sensor = params_.sensor_frame.empty() ? header_frame : params_.sensor_frame;
    try {
      const auto T = tf_buffer_.lookupTransform(params_.world_frame, sensor, stamp,
                                                ros::Duration(params_.tf_timeout_s));
      const auto& t = T.transform.translation;
      const auto& q = T.transform.rotation;
      return Pose{t.x, t.y, t.z, q.x, q.y, q.z, q.w};
    } catch (const tf2::TransformException& e) {
      ROS_WARN_THROTTLE(5.0, "sonomap: no pose of '%s' in '%s' at %.6f s: %s (frame skipped)",
                        sensor.c_str(), params_.world_frame.c_str(), stamp.toSec(), e.what());
      return std::nullopt;
    }
  }

  void count(FrameResult result, const std::string& message) {
    {
      std::lock_guard<std::mutex> lock(counts_mutex_);
      if (result == FrameResult::kAdded) ++counts_.added;
      if (result == FrameResult::kBadInput) ++counts_.bad;
      if (result == FrameResult::kStopped && counts_.error.empty()) {
        counts_.error = message;
        ROS_ERROR("sonomap: mapping stopped: %s (call ~reset to start over)", message.c_str());
      }
    }
    if (result == FrameResult::kBadInput) {
      ROS_WARN_THROTTLE(5.0, "sonomap: frame skipped: %s", message.c_str());
    }
    publishStatus();
  }

  bool received(const ros::Time& stamp, const std::string& frame_id, Pose* pose) {
    {
      std::lock_guard<std::mutex> lock(counts_mutex_);
      ++counts_.received;
    }
    const auto p = poseAt(frame_id, stamp);
    if (!p) {
      {
        std::lock_guard<std::mutex> lock(counts_mutex_);
        ++counts_.no_pose;
      }
      publishStatus();
      return false;
    }
    *pose = *p;
    return true;
  }

  void onRgbd(const sensor_msgs::ImageConstPtr& depth, const sensor_msgs::ImageConstPtr& color,
              const sensor_msgs::CameraInfoConstPtr& info) {
    Pose pose;
    if (!received(depth->header.stamp, depth->header.frame_id, &pose)) return;
    std::ostringstream source;
    source << depth_sub_.getTopic() << " at " << std::fixed << depth->header.stamp.toSec() << " s";
    std::string message;
    const FrameResult result = core_->addRgbd(dataOf(*depth), dataOf(*color), cameraOf(*info), pose,
                                              depth->header.stamp.toSec(), source.str(), &message);
    count(result, message);
  }

  void onInfo(const sensor_msgs::CameraInfoConstPtr& info) {
    std::lock_guard<std::mutex> lock(counts_mutex_);
    last_info_ = info;
  }

  void onCloud(const sensor_msgs::PointCloud2ConstPtr& msg) {
    Pose pose;
    if (!received(msg->header.stamp, msg->header.frame_id, &pose)) return;
    CloudData cloud{msg->width,
                    msg->height,
                    {},
                    msg->is_bigendian != 0,
                    msg->point_step,
                    msg->row_step,
                    msg->data.data(),
                    msg->data.size()};
    for (const auto& f : msg->fields)
      cloud.fields.push_back({f.name, f.offset, f.datatype, f.count});
    std::optional<CameraModel> camera;
    {
      std::lock_guard<std::mutex> lock(counts_mutex_);
      if (last_info_) camera = cameraOf(*last_info_);
    }
    std::ostringstream source;
    source << cloud_sub_.getTopic() << " at " << std::fixed << msg->header.stamp.toSec() << " s";
    std::string message;
    const FrameResult result = core_->addCloud(cloud, camera ? &*camera : nullptr, pose,
                                               msg->header.stamp.toSec(), source.str(), &message);
    count(result, message);
  }

  void publishStatus() {
    std_msgs::String msg;
    {
      std::lock_guard<std::mutex> lock(counts_mutex_);
      const nlohmann::ordered_json status = {{"frames_received", counts_.received},
                                             {"frames_added", counts_.added},
                                             {"skipped_no_pose", counts_.no_pose},
                                             {"skipped_bad", counts_.bad},
                                             {"error", counts_.error}};
      // An error naming a file whose name is not UTF-8 must not throw here.
      msg.data = status.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    }
    status_pub_.publish(msg);
  }

  void onPublish(const ros::WallTimerEvent&) {
    const bool markers = markers_pub_.getNumSubscribers() > 0;
    const bool voxels = voxels_pub_.getNumSubscribers() > 0;
    if (!markers && !voxels) return;
    const OccupiedVoxels occupied = core_->occupied();
    const ros::Time now = ros::Time::now();
    if (voxels) voxels_pub_.publish(occupiedVoxelCloud(occupied, params_.world_frame, now));
    if (markers) {
      markers_pub_.publish(occupiedVoxelMarkers(
          occupied, params_.world_frame, now,
          params_.marker_color == "color" ? MarkerColoring::kColor : MarkerColoring::kMaterial));
    }
  }

  void onAcoustics(const ros::WallTimerEvent&) {
    std_msgs::String msg;
    std::string message;
    if (!core_->acousticsJson(&msg.data, &message)) {
      ROS_DEBUG("sonomap: no acoustic report yet: %s", message.c_str());
      return;
    }
    acoustics_pub_.publish(msg);
  }

  bool onSave(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
    res.success = core_->save(params_.output_dir, &res.message);
    if (res.success) {
      ROS_INFO("sonomap: %s", res.message.c_str());
    } else {
      ROS_ERROR("sonomap: save failed: %s", res.message.c_str());
    }
    return true;
  }

  bool onReset(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
    res.success = core_->reset(&res.message);
    {
      std::lock_guard<std::mutex> lock(counts_mutex_);
      counts_ = {};
    }
    publishStatus();
    return true;
  }

  struct Counts {
    std::size_t received = 0;
    std::size_t added = 0;
    std::size_t no_pose = 0;  ///< no TF pose at the stamp
    std::size_t bad = 0;      ///< images or clouds that could not be converted
    std::string error;        ///< the session's first error: it stopped
  };

  ros::NodeHandle nh_, pnh_;
  NodeParams params_;
  std::unique_ptr<MappingCore> core_;
  tf2_ros::Buffer tf_buffer_;
  tf2_ros::TransformListener tf_listener_;

  std::mutex counts_mutex_;  // counts_, last_info_
  Counts counts_;
  sensor_msgs::CameraInfoConstPtr last_info_;

  message_filters::Subscriber<Image> depth_sub_, color_sub_;
  message_filters::Subscriber<CameraInfo> info_sub_;
  std::unique_ptr<message_filters::Synchronizer<ExactPolicy>> exact_;
  std::unique_ptr<message_filters::Synchronizer<ApproximatePolicy>> approximate_;
  ros::Subscriber cloud_sub_, info_only_sub_;
  ros::Publisher markers_pub_, voxels_pub_, acoustics_pub_, status_pub_;
  ros::ServiceServer save_srv_, reset_srv_;
  ros::WallTimer publish_timer_, acoustics_timer_;
};

}  // namespace
}  // namespace sonomap::ros_node

int main(int argc, char** argv) {
  ros::init(argc, argv, "sonomap");
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  sonomap::ros_node::SonomapNode node(nh, pnh);
  std::string error;
  if (!node.start(&error)) {
    std::fprintf(stderr, "sonomap_ros: error: %s\n", error.c_str());
    return 1;
  }
  // Two threads: a frame being labelled does not hold up the timers and services.
  ros::AsyncSpinner spinner(2);
  spinner.start();
  ros::waitForShutdown();
  spinner.stop();
  return node.finish();
}
