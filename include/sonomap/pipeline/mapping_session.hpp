#pragma once
// One mapping run as an object: frames in (addFrame, from a dataset loop, a ROS callback or
// Python), the material map out (finish). Offline, every frame is labelled and back-projected on
// the caller's thread while the previous one is integrated on the session's; in real time, frames
// go into a bounded queue (the oldest is dropped when the mapper falls behind), the mapper thread
// integrates geometry and color of every frame it takes, and keyframes are labelled by a worker
// thread whose labels are added to that keyframe's own points. The map can be copied while the
// run goes on (snapshot), checkpoints are written through the after-frame callback, and the
// run's outputs are one call (writeOutputs).

#include <chrono>
#include <cstddef>
#include <filesystem>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "sonomap/pipeline/geometry_mapping.hpp"
#include "sonomap/pipeline/keyframe_selector.hpp"
#include "sonomap/pipeline/map_config.hpp"
#include "sonomap/pipeline/map_outputs.hpp"
#include "sonomap/pipeline/realtime_mapping.hpp"

namespace sonomap::pipeline {

class PerceptionLabeling;

/// How a session integrates frames (the engine's options; MappingSession::create fills them from
/// a MapConfig).
struct SessionOptions {
  io::CloudOptions cloud;
  map::IntegrationOptions integration;
  /// Labels a frame's sensor-frame cloud: offline on the caller's thread for every frame, in real
  /// time on the worker for keyframes. Empty: categories only where frames carry them.
  CloudLabeler labeler;
  /// Offline, when set: used instead of `labeler`; its first stage (the network) runs in
  /// addFrame, its second (CRF, point labels) with the integration on the session's thread, so
  /// the network of the next frame overlaps them. The map is the same either way.
  StagedCloudLabeler staged_labeler;
  MapGuard guard;
  FrameCallback after_frame;  ///< after every `after_frame_every` integrated frames
  std::size_t after_frame_every = 1;
  /// Position (in the caller's sequence) of the first frame added: the after-frame callback gets
  /// positions from here on (a resumed run starts at its checkpoint's).
  std::size_t first_position = 0;
  /// Called after each integrated frame with (frames done, `frames_expected`); real time counts
  /// dropped frames as done.
  ProgressCallback progress;
  std::size_t frames_expected = 0;

  bool realtime = false;
  KeyframePolicy keyframes;        ///< real time: which frames get labels
  std::size_t queue_capacity = 4;  ///< real time: frames waiting for the mapper
  /// Real time: a full queue drops its oldest frame (a live sensor does not wait); false:
  /// addFrame waits for room (a replay as fast as the mapper goes loses nothing).
  bool drop_when_full = true;
};

/// A finished session's counts: the common ones, and the mode's own.
struct SessionStats {
  bool realtime = false;
  std::size_t frames_added = 0;
  std::size_t frames_integrated = 0;
  std::size_t points = 0;
  double wall_s = 0.0;  ///< from the first frame added to the end of finish()
  Eigen::Vector3d camera_up_sum_W = Eigen::Vector3d::Zero();
  GeometryMappingStats offline;  ///< when !realtime
  RealtimeStats live;            ///< when realtime
};

/// What MappingSession::create needs beyond the config.
struct SessionSetup {
  /// Checkpoints (config.checkpoint.every_frames) and frame figures (config.output.render_frames)
  /// go here; empty: neither.
  std::filesystem::path output_dir;
  std::string dataset;  ///< recorded in checkpoints (`sonomap map --resume` compares it)
  /// A resumed run: the checkpoint's map, and the position of the frame that comes next.
  std::optional<map::VoxelMap> resume_map;
  std::size_t first_position = 0;
  std::vector<std::filesystem::path> models_dirs;  ///< searched before the default folders
  ProgressCallback progress;
  std::size_t frames_expected = 0;
};

class MappingSession {
 public:
  /// An engine over `map` (usually empty; a checkpoint's map to resume).
  MappingSession(map::VoxelMap map, SessionOptions options);
  /// Stops the threads; frames not yet integrated are lost (call finish() to keep them).
  ~MappingSession();
  MappingSession(const MappingSession&) = delete;
  MappingSession& operator=(const MappingSession&) = delete;

  /// A session for `config` (validated): its map options, the perception chain it names (or the
  /// default model; `warning` says when that is not installed and labels are off), the real-time
  /// settings, guards and checkpoints.
  [[nodiscard]] static Expected<std::unique_ptr<MappingSession>> create(
      const MapConfig& config, SessionSetup setup = {}, std::string* warning = nullptr);

  /// Takes one frame. Errors (a frame that cannot be back-projected, a guard, a labeler or
  /// checkpoint error, a frame added after finish) stop the run: this and every later call
  /// return the first one, and the map keeps what was integrated before it.
  [[nodiscard]] Status addFrame(Frame frame);

  /// A copy of the map as it is now (between two integrations), for publishing during the run.
  [[nodiscard]] map::VoxelMap snapshot() const;

  /// Integrates what is still queued or in flight, stops the threads and returns the counts (or
  /// the run's first error). The map stays readable through map(); later calls return the same.
  [[nodiscard]] Expected<SessionStats> finish();

  /// The map; only stable once finish() has returned (before, use snapshot()).
  [[nodiscard]] const map::VoxelMap& map() const { return map_; }
  /// Moves the map out (after finish()).
  [[nodiscard]] map::VoxelMap takeMap() { return std::move(map_); }

  /// After finish(): the outputs config.output selects (map.smap, exports, mesh, acoustics,
  /// renders) and config.yaml, each written atomically into `dir`; the checkpoint there is
  /// removed once they are all written. Sessions built from options alone write with the default
  /// output settings.
  [[nodiscard]] Expected<MapOutputs> writeOutputs(const std::filesystem::path& dir) const;

  [[nodiscard]] bool realtime() const { return options_.realtime; }
  [[nodiscard]] const SessionOptions& options() const { return options_; }
  /// The perception chain of a session made by create() with labels on; else nullptr.
  [[nodiscard]] const std::shared_ptr<PerceptionLabeling>& labeling() const { return labeling_; }

 private:
  class RealtimeQueue;
  class SegmentationWorker;
  struct Arrival;
  struct KeyframeJob;

  Status addOffline(Frame frame, std::size_t position);
  Status addRealtime(Frame frame, std::size_t position);
  void integrateOffline(WorldScan scan, std::size_t position);
  void runMapper();
  void applyLabels(KeyframeJob& job);
  void fail(Error error);
  [[nodiscard]] std::optional<Error> failure() const;

  map::VoxelMap map_;
  SessionOptions options_;
  std::shared_ptr<PerceptionLabeling> labeling_;  // keeps the labeler's chain alive
  std::optional<MapConfig> config_;               // set by create(): outputs, config.yaml
  mutable std::mutex map_mutex_;                  // held while the map changes
  mutable std::mutex state_mutex_;                // failure_
  std::optional<Error> failure_;
  std::optional<Expected<SessionStats>> result_;
  std::size_t added_ = 0;
  std::optional<std::chrono::steady_clock::time_point> wall_start_;
  PoseJumpGuard pose_jumps_;
  SessionStats stats_;

  // Offline: the integration of the previous frame, running on its own thread.
  std::future<void> integrating_;

  // Real time: the queue, the mapper thread, the keyframe worker.
  std::unique_ptr<RealtimeQueue> queue_;
  std::unique_ptr<SegmentationWorker> worker_;
  std::thread mapper_;
};

/// Feeds the frames `range` of `source` (clipped to its size) into `session`, read on this thread
/// (so decoding overlaps the session's work) at `sensor_rate_hz` as a camera would deliver them
/// (0: as fast as the session takes them). A frame that cannot be read ends the replay with its
/// error; so does the session's first error. `read_s`, if given, gets the decoding time.
[[nodiscard]] Status replay(const io::FrameSource& source, const FrameRange& range,
                            MappingSession& session, double sensor_rate_hz = 0.0,
                            double* read_s = nullptr);

/// The map guard a config asks for (map.max_memory_mib, map.extent_m).
[[nodiscard]] MapGuard guardOf(const MapConfig& config);

}  // namespace sonomap::pipeline
