#pragma once
// Reader for TUM RGB-D benchmark folders (rgbd_dataset_freiburgN_*): rgb.txt, depth.txt,
// groundtruth.txt and the rgb/ and depth/ PNGs they list.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sonomap/core/image.hpp"
#include "sonomap/core/intrinsics.hpp"
#include "sonomap/core/transform.hpp"
#include "sonomap/io/frame_source.hpp"

namespace sonomap::io {

struct TumOptions {
  double max_association_dt_s = 0.02;  ///< a depth image takes the nearest rgb image within this
  double max_pose_gap_s = 0.1;  ///< bracketing ground-truth samples may be at most this apart
  double depth_scale_m = 1.0 / 5000.0;  ///< TUM depth PNGs store 5000 units per metre
};

/// Why depth images were not turned into frames.
struct TumStats {
  std::size_t depth_images = 0;      ///< lines in depth.txt
  std::size_t frames = 0;            ///< frames served
  std::size_t skipped_no_color = 0;  ///< no rgb image within max_association_dt_s
  std::size_t skipped_no_pose = 0;   ///< no bracketing ground-truth pair within max_pose_gap_s
};

/// True if `folder` holds rgb.txt and depth.txt.
[[nodiscard]] bool looksLikeTum(const std::filesystem::path& folder);

/// The standard TUM intrinsics for a folder name containing "freiburg1/2/3", else the ROS
/// default (525, 525, 319.5, 239.5); 640x480.
[[nodiscard]] PinholeIntrinsics tumDefaultIntrinsics(const std::string& folder_name);

/// One ground-truth sample of groundtruth.txt.
struct TumPoseSample {
  double timestamp_s = 0.0;
  Transform T_W_S = Transform::Identity();
};

/// Interpolates the pose at `timestamp_s` between the bracketing samples (sorted by time): linear
/// translation, slerp rotation. nullopt if `timestamp_s` is outside the samples or the bracketing
/// samples are more than `max_gap_s` apart.
[[nodiscard]] std::optional<Transform> interpolatePose(const std::vector<TumPoseSample>& samples,
                                                       double timestamp_s, double max_gap_s);

/// A TUM RGB-D folder. Each depth.txt line with an rgb image within the association window and
/// a ground-truth pose becomes a frame (in depth.txt order); Frame.index is its 0-based line
/// position among the depth.txt entries, timestamp_s the depth timestamp, and T_W_S the
/// ground-truth pose interpolated at that timestamp. Intrinsics: camera-intrinsics.txt (3x3 K)
/// in the folder if present, for images of any size (read() takes the size from the frame's
/// depth image and rejects a principal point outside it); else tumDefaultIntrinsics(folder
/// name), which is for 640x480 images only.
///
/// Ground-truth label images (optional, for evaluation; never put into Frame::categories): a
/// `labels.txt` ('timestamp filename', associated to each depth image like rgb.txt) or else a
/// `labels/` folder holding a file named like each frame's depth image. 8-bit single-channel
/// PNGs of category ids 0..7 and 255 (unknown), the size of the depth image.
class TumSource final : public FrameSource {
 public:
  /// Parses the three lists and associates them; images are read by read().
  [[nodiscard]] static Expected<std::unique_ptr<TumSource>> open(
      const std::filesystem::path& folder, const TumOptions& options = {});

  [[nodiscard]] std::size_t size() const override { return frames_.size(); }
  [[nodiscard]] Expected<Frame> read(std::size_t position) const override;
  [[nodiscard]] std::string description() const override;

  /// True if the folder has ground-truth labels: a labels.txt or a labels/ folder.
  [[nodiscard]] bool hasLabels() const;
  /// The ground-truth label image of the frame read(position) returns. Errors (naming the file
  /// and the frame): no labels in the folder, no label image for this frame, a PNG that is not
  /// 8-bit single-channel, a size other than the depth image's, a value other than 0..7 or 255.
  [[nodiscard]] Expected<Image<std::uint8_t>> readLabels(std::size_t position) const;

  [[nodiscard]] const TumStats& stats() const { return stats_; }
  /// The K of the folder. From camera-intrinsics.txt its width_px/height_px are 0: the size is
  /// each frame's (Frame::intrinsics). The built-in defaults are 640x480.
  [[nodiscard]] const PinholeIntrinsics& intrinsics() const { return intrinsics_; }

  /// One associated frame: the files and times it is made of.
  struct Entry {
    std::size_t depth_line_index = 0;
    double depth_timestamp_s = 0.0;
    double rgb_timestamp_s = 0.0;
    std::filesystem::path depth_path;
    std::filesystem::path rgb_path;
    Transform T_W_S = Transform::Identity();
    /// The ground-truth label image; empty without labels or if labels.txt has none within
    /// max_association_dt_s of the depth timestamp.
    std::filesystem::path label_path;
  };
  [[nodiscard]] const std::vector<Entry>& entries() const { return frames_; }

 private:
  TumSource() = default;

  std::filesystem::path folder_;
  TumOptions options_;
  TumStats stats_;
  PinholeIntrinsics intrinsics_;
  std::filesystem::path intrinsics_path_;   ///< camera-intrinsics.txt, empty for the defaults
  std::filesystem::path labels_list_path_;  ///< labels.txt if present
  std::filesystem::path labels_dir_;        ///< labels/ if present and there is no labels.txt
  std::vector<Entry> frames_;
};

}  // namespace sonomap::io
