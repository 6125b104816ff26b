// MappingSession from a run's config, and the run's outputs.

#include <set>

#include "sonomap/core/atomic_file.hpp"
#include "sonomap/pipeline/checkpoint.hpp"
#include "sonomap/pipeline/mapping_session.hpp"
#include "sonomap/pipeline/perception_labeling.hpp"

namespace sonomap::pipeline {

MapGuard guardOf(const MapConfig& config) {
  MapGuard guard;
  guard.max_memory_bytes = static_cast<std::size_t>(config.map.max_memory_mib * 1024.0 * 1024.0);
  if (config.map.extent_m.size() == 6) {
    const auto& e = config.map.extent_m;
    guard.extent_W =
        Eigen::AlignedBox3d(Eigen::Vector3d(e[0], e[1], e[2]), Eigen::Vector3d(e[3], e[4], e[5]));
  }
  return guard;
}

Expected<std::unique_ptr<MappingSession>> MappingSession::create(const MapConfig& config,
                                                                 SessionSetup setup,
                                                                 std::string* warning) {
  if (const Status s = config.validate(); !s) return s.error();
  map::MapOptions map_options;
  map_options.resolution_m = config.map.resolution_m;
  if (const Status s = map_options.validate(); !s) return s.error();
  if (setup.resume_map && setup.resume_map->resolution_m() != config.map.resolution_m) {
    return makeError("resume: the checkpoint's map has a resolution of {} m, the run's is {} m",
                     setup.resume_map->resolution_m(), config.map.resolution_m);
  }

  SessionOptions options;
  options.cloud.stride_px = config.input.stride_px;
  options.cloud.min_depth_m = config.input.min_depth_m;
  options.cloud.max_depth_m = config.input.max_depth_m;
  options.integration.max_range_m = config.map.max_range_m;
  options.integration.threads = config.map.threads;
  options.integration.ray_subsampling = raySubsamplingOf(config.map.rays);
  options.guard = guardOf(config);
  options.first_position = setup.first_position;
  options.progress = std::move(setup.progress);
  options.frames_expected = setup.frames_expected;
  options.realtime = config.realtime.enabled;
  options.keyframes = {config.realtime.keyframe_interval, config.realtime.keyframe_translation_m,
                       config.realtime.keyframe_rotation_deg};
  options.queue_capacity = static_cast<std::size_t>(config.realtime.queue_capacity);
  // Paced by a sensor, frames that arrive while the queue is full are dropped; replayed as fast
  // as the mapper goes, none is.
  options.drop_when_full = config.realtime.sensor_rate_hz > 0.0;

  auto labeling = PerceptionLabeling::create(config.perception, warning, setup.models_dirs);
  if (!labeling) return labeling.error();
  if (*labeling) {
    std::set<std::size_t> figures;
    if (!setup.output_dir.empty()) {
      figures.insert(config.output.render_frames.begin(), config.output.render_frames.end());
    }
    // Offline, the network of the next frame runs beside this frame's CRF and integration.
    if (config.realtime.enabled) {
      options.labeler = (*labeling)->labeler(std::move(figures), setup.output_dir / "frames");
    } else {
      options.staged_labeler =
          (*labeling)->stagedLabeler(std::move(figures), setup.output_dir / "frames");
    }
  }
  if (config.checkpoint.every_frames > 0 && !setup.output_dir.empty()) {
    options.after_frame = [dir = setup.output_dir, dataset = setup.dataset,
                           yaml = mapConfigToYaml(config)](std::size_t next,
                                                           const map::VoxelMap& current) -> Status {
      return writeCheckpoint(dir, current, {next, dataset, yaml, ""});
    };
    options.after_frame_every = static_cast<std::size_t>(config.checkpoint.every_frames);
  }

  map::VoxelMap map = setup.resume_map ? std::move(*setup.resume_map) : map::VoxelMap(map_options);
  auto session = std::make_unique<MappingSession>(std::move(map), std::move(options));
  session->labeling_ = std::move(*labeling);
  session->config_ = config;
  return session;
}

Expected<MapOutputs> MappingSession::writeOutputs(const std::filesystem::path& dir) const {
  if (!result_) return makeError("mapping session: writeOutputs() before finish()");
  if (!*result_) return result_->error();
  const MapConfig config = config_.value_or(MapConfig{});
  auto outputs = writeMapOutputs(map_, config.output, dir, sceneUp(stats_.camera_up_sum_W));
  if (!outputs) return outputs.error();
  if (config_) {
    const std::filesystem::path path = dir / "config.yaml";
    const Status written = writeFileAtomically(path, [&](std::ostream& o) -> Status {
      o << "# the effective config of this run (sonomap map --config " << path.string() << ")\n"
        << mapConfigToYaml(*config_);
      return {};
    });
    if (!written) return written.error();
    outputs->files.emplace_back("config.yaml");
  }
  removeCheckpoint(dir);
  return outputs;
}

}  // namespace sonomap::pipeline
