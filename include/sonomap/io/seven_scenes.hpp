#pragma once
// Reader for Microsoft 7-Scenes sequence folders: frame-NNNNNN.{color.jpg,depth.png,pose.txt}
// and camera-intrinsics.txt (the depth camera's 3x3 K).

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "sonomap/core/intrinsics.hpp"
#include "sonomap/io/frame_source.hpp"

namespace sonomap::io {

/// How the color image is brought onto the depth pixel grid. 7-Scenes color and depth come from
/// different Kinect sensors and are not registered (docs/datasets.md).
enum class ColorRegistration {
  kSameIndex,  ///< depth pixel (u, v) takes color pixel (u, v), as most 7-Scenes users do
  kReproject,  ///< depth pixel back-projected, moved into the color camera, projected with its K
};

struct SevenScenesOptions {
  ColorRegistration registration = ColorRegistration::kReproject;
  /// Nominal Kinect v1 RGB camera (the focal length DSAC++/DSAC* use for 7-Scenes color), used by
  /// kReproject. On the RedKitchen frames these values sit within 3 px / 1 px of a least-squares
  /// fit of depth edges to color edges (docs/datasets.md).
  double color_fx_px = 525.0;
  double color_fy_px = 525.0;
  double color_cx_px = 320.0;
  double color_cy_px = 240.0;
  /// Position of the color camera along the depth camera's x axis (Kinect v1: 2.5 cm), in m.
  double color_offset_x_m = 0.025;
  double depth_scale_m = 0.001;  ///< metres per raw depth unit (millimetres)
  double frame_rate_hz = 30.0;   ///< timestamp_s = frame number / frame_rate_hz
};

/// True if `folder` holds at least one frame-NNNNNN.depth.png file.
[[nodiscard]] bool looksLikeSevenScenes(const std::filesystem::path& folder);

/// A 7-Scenes sequence folder. Frames are the frame-NNNNNN.depth.png files found by listing the
/// folder (gaps allowed), in increasing number; Frame.index is that number. Frames carry
/// depth-camera intrinsics and color resampled onto the depth grid.
class SevenScenesSource final : public FrameSource {
 public:
  /// Lists the folder, reads camera-intrinsics.txt and checks that every frame has its color and
  /// pose files; image and pose contents are checked by read().
  [[nodiscard]] static Expected<std::unique_ptr<SevenScenesSource>> open(
      const std::filesystem::path& folder, const SevenScenesOptions& options = {});

  [[nodiscard]] std::size_t size() const override { return frame_numbers_.size(); }
  [[nodiscard]] Expected<Frame> read(std::size_t position) const override;
  [[nodiscard]] std::string description() const override;

  /// The file number of each position.
  [[nodiscard]] const std::vector<std::size_t>& frameNumbers() const { return frame_numbers_; }
  /// Depth-camera intrinsics from camera-intrinsics.txt. width_px/height_px are 0: the size is
  /// each frame's depth image's (Frame::intrinsics, which read() checks: principal point inside).
  [[nodiscard]] const PinholeIntrinsics& intrinsics() const { return intrinsics_; }

 private:
  SevenScenesSource() = default;
  [[nodiscard]] std::filesystem::path framePath(std::size_t number, const char* suffix) const;

  std::filesystem::path folder_;
  SevenScenesOptions options_;
  std::vector<std::size_t> frame_numbers_;
  PinholeIntrinsics intrinsics_;
};

/// Reads a 7-Scenes pose file (4x4 camera-to-world, row-major text) as T_W_S; errors name the
/// file and, for malformed text, the line.
[[nodiscard]] Expected<Transform> readSevenScenesPose(const std::filesystem::path& path);

}  // namespace sonomap::io
