#pragma once
// Real-time mapping: a sensor thread delivers frames at the sensor rate into a bounded queue
// (the oldest frame is dropped when the mapper falls behind, as a robot's driver would); the
// mapper integrates the geometry and color of every frame it gets; keyframes go to a
// segmentation worker (CNN + CRF), and when their labels come back they are added to the
// material histograms of that keyframe's own points only. Frames that are not keyframes update
// occupancy and color only.

#include <cstddef>
#include <vector>

#include "sonomap/pipeline/geometry_mapping.hpp"
#include "sonomap/pipeline/keyframe_selector.hpp"

namespace sonomap::pipeline {

struct RealtimeOptions {
  FrameRange frames;
  io::CloudOptions cloud;
  map::IntegrationOptions integration;
  /// Labels a keyframe's sensor-frame cloud; runs on the worker thread. Empty: no labels (frames
  /// carrying ground-truth categories still integrate them with their geometry).
  CloudLabeler labeler;
  KeyframePolicy keyframes;
  double sensor_rate_hz = 30.0;    ///< frame arrival rate; 0: as fast as the mapper takes them
  std::size_t queue_capacity = 4;  ///< frames waiting for the mapper
  /// Decode every frame before the clock starts, so the sensor thread delivers decoded frames as
  /// a camera driver does (a dataset replay otherwise also pays JPEG/PNG decoding).
  bool preload = false;
  MapGuard guard;
  FrameCallback after_frame;  ///< on the mapper thread, after every `after_frame_every` frames
  std::size_t after_frame_every = 1;
};

struct RealtimeStats {
  std::size_t frames_offered = 0;               ///< frames the sensor delivered
  std::size_t frames_integrated = 0;            ///< frames the mapper integrated
  std::size_t frames_dropped = 0;               ///< frames dropped because the queue was full
  std::size_t keyframes = 0;                    ///< keyframes handed to the worker
  std::vector<std::size_t> keyframe_positions;  ///< their positions in the source
  std::size_t keyframes_labelled = 0;           ///< keyframes whose labels reached the map
  std::size_t labels_added = 0;                 ///< point labels added to voxel histograms
  std::size_t points = 0;                       ///< points integrated
  std::vector<double> geometry_ms;       ///< per integrated frame: back-projection + integration
  std::vector<double> labelling_ms;      ///< per keyframe: the labeler's wall time
  std::vector<double> label_latency_ms;  ///< per keyframe: frame arrival to labels in the map
  double preload_s = 0.0;
  double wall_s = 0.0;  ///< from the first frame offered to the last labels added
  Eigen::Vector3d camera_up_sum_W = Eigen::Vector3d::Zero();  ///< as in GeometryMappingStats

  [[nodiscard]] double geometryFps() const;  ///< frames integrated per second of wall time
  [[nodiscard]] double keyframeHz() const;   ///< keyframes labelled per second of wall time
};

/// Runs the real-time pipeline over `source`'s frames. The first error (a frame that fails to
/// load, a labeler error, a guard) stops the run; the map keeps what was integrated.
[[nodiscard]] Expected<RealtimeStats> mapRealtime(const io::FrameSource& source, map::VoxelMap& map,
                                                  const RealtimeOptions& options,
                                                  const ProgressCallback& progress = {});

/// Median of `values` (0 for none).
[[nodiscard]] double median(std::vector<double> values);

}  // namespace sonomap::pipeline
