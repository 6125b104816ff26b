#pragma once
// Geometry-and-color mapping of a dataset: frames -> world clouds -> VoxelMap, with the next
// frame decoded in the background while the current one is integrated.

#include <cstddef>
#include <functional>
#include <limits>
#include <optional>

#include <Eigen/Geometry>

#include "sonomap/io/frame_source.hpp"
#include "sonomap/io/rgbd_to_cloud.hpp"
#include "sonomap/map/voxel_map.hpp"
#include "sonomap/pipeline/map_config.hpp"

namespace sonomap::pipeline {

/// Frames [first, last) by position in the source; `last` is clipped to the source's size.
struct FrameRange {
  std::size_t first = 0;
  std::size_t last = std::numeric_limits<std::size_t>::max();
};

/// A frame ready for integration: the sensor origin and the cloud in the world frame.
struct WorldScan {
  std::size_t frame_index = 0;
  Eigen::Vector3f origin_W = Eigen::Vector3f::Zero();
  /// The camera's "up" (-y of the optical frame) in the world frame.
  Eigen::Vector3d camera_up_W = Eigen::Vector3d::UnitZ();
  PointCloud cloud_W;
  io::CloudStats cloud_stats;
};

/// Labels a frame's sensor-frame cloud: fills cloud_S.categories (e.g. with the perception
/// chain). Runs on the loading thread, so labelling overlaps with ray casting.
using CloudLabeler = std::function<Status(const Frame& frame, PointCloud& cloud_S)>;

/// The second stage of a StagedCloudLabeler (e.g. the CRF and the point labels), run later and
/// on another thread, in frame order, on a cloud with the first stage's points and pixel index
/// (its world-frame copy).
using LabelFinisher = std::function<Status(PointCloud& cloud)>;
/// A labeler in two stages, so that the network of frame k + 1 runs while frame k is finished
/// and integrated: the first stage (the network) runs on the loading thread and returns the
/// second; an empty finisher means the first stage labelled cloud_S completely.
using StagedCloudLabeler =
    std::function<Expected<LabelFinisher>(const Frame& frame, PointCloud& cloud_S)>;

/// A labeler that copies the frame's ground-truth category image (synthetic scenes) onto the
/// points through their pixel index; errors for frames without one.
[[nodiscard]] CloudLabeler groundTruthLabeler();

/// Back-projects a frame (io::depthToCloud), labels it when `labeler` is set, and moves it into
/// the world frame with T_W_S.
[[nodiscard]] Expected<WorldScan> frameToWorldScan(const Frame& frame,
                                                   const io::CloudOptions& options,
                                                   const CloudLabeler& labeler = {});
/// The same with a staged labeler's first stage; its finisher goes to `finisher`.
[[nodiscard]] Expected<WorldScan> frameToWorldScan(const Frame& frame,
                                                   const io::CloudOptions& options,
                                                   const StagedCloudLabeler& labeler,
                                                   LabelFinisher* finisher);

/// The library's ray subsampling for a config's ray mode.
[[nodiscard]] constexpr map::RaySubsampling raySubsamplingOf(RayMode mode) {
  switch (mode) {
    case RayMode::kExact:
      return map::RaySubsampling::kNone;
    case RayMode::kVoxel:
      return map::RaySubsampling::kPerEndpointVoxel;
    case RayMode::kOctant:
      break;
  }
  return map::RaySubsampling::kPerEndpointOctant;
}

/// Limits that stop a run with a clear error before it exhausts memory.
struct MapGuard {
  /// Map storage plus its per-scan buffers (memoryBytes + scratchBytes); 0: no limit.
  std::size_t max_memory_bytes = 0;
  /// Sensor origins and points must lie in this world-frame box; empty: no limit.
  std::optional<Eigen::AlignedBox3d> extent_W;
  /// The sensor may move at most this far between consecutive frames: a larger step is a wrong
  /// pose (millimetres read as metres, a corrupt pose file), reported with its frame before it
  /// spreads the map over kilometres. A robot at 30 Hz moves centimetres per frame; <= 0: off.
  double max_pose_jump_m = 50.0;
};

/// Remembers the previous frame's sensor origin; check() errors when a frame's origin is more
/// than guard.max_pose_jump_m from it, naming both frames.
class PoseJumpGuard {
 public:
  [[nodiscard]] Status check(const WorldScan& scan, const MapGuard& guard);

 private:
  std::optional<Eigen::Vector3f> previous_W_;
  std::size_t previous_index_ = 0;
};

/// Errors if the scan's origin or a point leaves the guard's extent (checked before integrating).
[[nodiscard]] Status checkExtent(const WorldScan& scan, const MapGuard& guard);
/// Errors if the map has grown beyond the guard's memory limit (checked after each frame).
[[nodiscard]] Status checkMemory(const map::VoxelMap& map, const MapGuard& guard,
                                 std::size_t frame_index);

/// Called after integrated frames with the position of the next frame to integrate; an error
/// stops the run (used for checkpoints).
using FrameCallback = std::function<Status(std::size_t next_position, const map::VoxelMap& map)>;

struct GeometryMappingOptions {
  FrameRange frames;
  io::CloudOptions cloud;
  map::IntegrationOptions integration;
  CloudLabeler labeler;  ///< empty: categories only where the frame carries them (ground truth)
  /// When set, used instead of `labeler`: its second stage overlaps the next frame's first.
  StagedCloudLabeler staged_labeler;
  MapGuard guard;
  FrameCallback after_frame;  ///< after every `after_frame_every` integrated frames
  std::size_t after_frame_every = 1;
};

struct GeometryMappingStats {
  std::size_t frames = 0;
  std::size_t points = 0;                 ///< points integrated
  std::size_t invalid_depth = 0;          ///< pixels without valid depth
  std::size_t out_of_depth_range = 0;     ///< pixels outside the depth range
  std::size_t skipped_nonfinite = 0;      ///< non-finite points the map skipped
  std::size_t frames_without_points = 0;  ///< frames with no valid depth in range
  double load_s = 0.0;       ///< decoding + back-projection (overlapped with integration)
  double integrate_s = 0.0;  ///< VoxelMap::integrateScan
  double wall_s = 0.0;
  /// Sum of the frames' camera "up" vectors: its direction is the scene's up for a camera held
  /// roughly level (datasets whose world frame is not z-up, e.g. 7-Scenes).
  Eigen::Vector3d camera_up_sum_W = Eigen::Vector3d::Zero();
};

/// Called after each integrated frame with (frames done, frames total).
using ProgressCallback = std::function<void(std::size_t, std::size_t)>;

/// Integrates the selected frames in order. Any frame that fails to load stops the run with its
/// error (the map keeps the frames integrated so far).
[[nodiscard]] Expected<GeometryMappingStats> mapGeometry(const io::FrameSource& source,
                                                         map::VoxelMap& map,
                                                         const GeometryMappingOptions& options,
                                                         const ProgressCallback& progress = {});

/// The positions selected by `range` in a source of `size` frames, or an error if none.
[[nodiscard]] Expected<FrameRange> clipRange(const FrameRange& range, std::size_t size);

}  // namespace sonomap::pipeline
