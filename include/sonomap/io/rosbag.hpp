#pragma once
// ROS 1 bags (format 2.0) as a frame source, and a writer that turns any frame source into a bag,
// without ROS installed: depth, color and camera_info images plus the sensor pose from TF.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "sonomap/core/intrinsics.hpp"
#include "sonomap/io/bag_options.hpp"
#include "sonomap/io/frame_source.hpp"

namespace sonomap::io {

/// Why depth images were not turned into frames.
struct BagStats {
  std::size_t depth_images = 0;
  std::size_t color_images = 0;
  std::size_t camera_infos = 0;
  std::size_t transforms = 0;  ///< TF samples on /tf and /tf_static
  std::size_t frames = 0;
  std::size_t skipped_no_color = 0;  ///< no color image within max_association_dt_s
  std::size_t skipped_no_pose = 0;   ///< a TF edge of the chain has no samples around the stamp
};

/// True if `path` is a regular file that starts like a ROS bag ("#ROSBAG V").
[[nodiscard]] bool looksLikeBag(const std::filesystem::path& path);

/// A ROS bag read as frames: every depth image on `depth_topic` with a color image within the
/// association window and a TF pose becomes a frame (in stamp order), timed by its header stamp.
/// The pose T_W_S chains the TF edges from world_frame down to sensor_frame, each interpolated at
/// the depth stamp (linear translation, slerp; /tf_static edges hold at all times). tf/tfMessage
/// (older bags) reads as tf2_msgs/TFMessage. Intrinsics: the camera_info nearest in time. Depth:
/// 16UC1 in millimetres (0 invalid) or 32FC1 in metres (NaN, inf, <= 0 invalid).
///
/// The bag is scanned once by open(); read() reads (and decompresses) only the chunks of one
/// frame, so several threads may read frames at once.
class BagSource final : public FrameSource {
 public:
  [[nodiscard]] static Expected<std::unique_ptr<BagSource>> open(const std::filesystem::path& bag,
                                                                 const BagOptions& options = {});
  ~BagSource() override;

  [[nodiscard]] std::size_t size() const override;
  [[nodiscard]] Expected<Frame> read(std::size_t position) const override;
  [[nodiscard]] std::string description() const override;
  [[nodiscard]] const BagStats& stats() const;
  /// The TF chain of the poses, world frame first, e.g. {"world", "kinect", "openni_rgb_frame"}.
  [[nodiscard]] const std::vector<std::string>& frameChain() const;

  struct Impl;

 private:
  explicit BagSource(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

enum class BagCompression { kNone, kBz2, kLz4 };
enum class BagDepthEncoding { k32FC1, k16UC1 };

struct BagWriteOptions {
  BagOptions topics;  ///< topic names (world_frame, sensor_frame: "world", "camera" if empty)
  BagCompression compression = BagCompression::kNone;
  /// k32FC1: metres as float, invalid as NaN (exact); k16UC1: millimetres, rounded.
  BagDepthEncoding depth_encoding = BagDepthEncoding::k32FC1;
  std::size_t first = 0;  ///< positions [first, last) of the source
  std::size_t last = static_cast<std::size_t>(-1);
  std::function<void(std::size_t done, std::size_t total)> progress;
};

/// Writes the frames of `source` as a ROS bag that BagSource and rosbag read: per frame a /tf
/// message (world -> sensor at the depth stamp), the depth and color images and the camera_info,
/// all stamped with the frame's timestamp. Written to a temporary file and renamed, so `bag` is
/// never left half-written. Frames without color, or cloud-only frames, are an error.
[[nodiscard]] Status writeBag(const FrameSource& source, const std::filesystem::path& bag,
                              const BagWriteOptions& options = {});

}  // namespace sonomap::io
