// `sonomap bench pipeline`: end-to-end rates of the whole system on one dataset, in one process:
// mapping only (geometry and color), offline (every frame segmented), and real-time (geometry of
// every frame at the sensor rate, keyframes segmented by the worker).

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "map_run.hpp"
#include "sonomap/io/frame_source.hpp"
#include "sonomap/map/map_file.hpp"
#include "sonomap/pipeline/realtime_mapping.hpp"

namespace sonomap::app {
namespace {

struct BenchPipelineArgs {
  std::string dataset;
  std::string frames = "0:300";
  std::string realtime_frames = "0:300";
  double resolution_m = 0.05;
  int threads = 1;
  std::string model;
  int image_width_px = 320;
  int image_height_px = 240;
  double sensor_rate_hz = 30.0;
  int keyframe_interval = 5;
  int cnn_threads = pipeline::MapConfig::Perception{}.cnn_threads;
  bool skip_offline = false;
  std::string config_path;  ///< perception section of a `sonomap map` YAML config
  /// A second perception config measured in the same process, for ratios (the flags do not
  /// apply to it).
  std::string baseline_config_path;
  // Set by the parser: whether the flag was given (it then wins over the config file).
  const CLI::Option* image_width_opt = nullptr;
  const CLI::Option* image_height_opt = nullptr;
  const CLI::Option* cnn_threads_opt = nullptr;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(i, v.size() - 1)];
}

/// Offline and real-time rates of one perception configuration.
double ratio(double a, double b) { return b > 0.0 ? a / b : 0.0; }

struct PerceptionRun {
  std::string description;
  int cnn_threads = 0;
  double offline_fps = 0.0;
  nlohmann::json offline = nullptr;
  double sequential_fps = 0.0;  ///< offline with the stages one after the other (the baseline)
  bool maps_identical = false;  ///< overlapped and sequential offline maps byte for byte
  pipeline::RealtimeStats realtime;
};

PerceptionRun measurePerception(const io::FrameSource& source,
                                const pipeline::MapConfig::Perception& perception,
                                const map::MapOptions& map_options,
                                const pipeline::GeometryMappingOptions& geometry,
                                const BenchPipelineArgs& args, const FrameRange& realtime_range) {
  const auto labeling = orFail(createLabeling(perception, "sonomap bench pipeline"));
  if (!labeling) fail(makeError("bench pipeline needs a segmentation model (--model)"));
  PerceptionRun run;
  run.description = labeling->description();
  run.cnn_threads = perception.cnn_threads;
  std::printf("\nlabels: %s, %d DNN thread(s)\n", run.description.c_str(), run.cnn_threads);

  // Offline: every frame segmented; the network of frame k + 1 beside the CRF and integration
  // of frame k (as `sonomap map` runs), then the same frames with the stages one after the other.
  if (!args.skip_offline) {
    pipeline::GeometryMappingOptions offline = geometry;
    offline.staged_labeler = labeling->stagedLabeler();
    map::VoxelMap offline_map(map_options);
    const auto before = labeling->totals();
    const std::size_t frames_before = labeling->frames();
    const auto o = orFail(pipeline::mapGeometry(source, offline_map, offline));
    run.offline_fps = static_cast<double>(o.frames) / o.wall_s;
    const auto t = labeling->totals();
    const double n = static_cast<double>(labeling->frames() - frames_before);
    run.offline = {
        {"frames", o.frames},
        {"wall_s", o.wall_s},
        {"projection_ms", (t.projection_ms - before.projection_ms) / n},
        {"hole_filling_ms", (t.hole_filling_ms - before.hole_filling_ms) / n},
        {"cnn_ms", (t.cnn_ms - before.cnn_ms) / n},
        {"crf_ms", (t.crf_ms - before.crf_ms) / n},
        {"labels_to_points_ms", (t.labeling_ms - before.labeling_ms) / n},
        {"integration_ms", 1e3 * o.integrate_s / static_cast<double>(o.frames)},
    };
    std::printf(
        "offline: %zu frames, every frame segmented, in %.1f s: %.2f frames/s "
        "(per frame: projection %.1f ms, hole filling %.1f ms, CNN %.0f ms, CRF %.1f ms, "
        "labels %.1f ms, integration %.1f ms)\n",
        o.frames, o.wall_s, run.offline_fps, run.offline["projection_ms"].get<double>(),
        run.offline["hole_filling_ms"].get<double>(), run.offline["cnn_ms"].get<double>(),
        run.offline["crf_ms"].get<double>(), run.offline["labels_to_points_ms"].get<double>(),
        run.offline["integration_ms"].get<double>());

    pipeline::GeometryMappingOptions sequential = geometry;
    sequential.labeler = labeling->labeler();
    map::VoxelMap sequential_map(map_options);
    const auto q = orFail(pipeline::mapGeometry(source, sequential_map, sequential));
    run.sequential_fps = static_cast<double>(q.frames) / q.wall_s;
    run.maps_identical = map::serializeMap(offline_map) == map::serializeMap(sequential_map);
    std::printf(
        "offline, stages one after the other: %.2f frames/s; overlapped / sequential = %.2fx; "
        "maps %s\n",
        run.sequential_fps, ratio(run.offline_fps, run.sequential_fps),
        run.maps_identical ? "byte-identical" : "DIFFER");
  }

  // Real-time: frames preloaded (a camera driver delivers decoded frames), paced at the sensor
  // rate; geometry of every frame, keyframes to the segmentation worker.
  pipeline::RealtimeOptions realtime;
  realtime.frames = realtime_range;
  realtime.cloud = geometry.cloud;
  realtime.integration = geometry.integration;
  realtime.labeler = labeling->labeler();
  realtime.keyframes = {args.keyframe_interval, 0.0, 0.0};
  realtime.sensor_rate_hz = args.sensor_rate_hz;
  realtime.preload = true;
  map::VoxelMap realtime_map(map_options);
  run.realtime = orFail(pipeline::mapRealtime(source, realtime_map, realtime));
  const auto& r = run.realtime;
  std::printf(
      "real-time at %.0f Hz: %zu of %zu frames integrated (%zu dropped), %.1f frames/s; geometry "
      "(back-projection + map) median %.1f ms, p95 %.1f ms, max %.1f ms per frame; %zu keyframes "
      "labelled at %.2f Hz (labelling median %.0f ms, p95 %.0f ms, latency median %.0f ms)\n",
      args.sensor_rate_hz, r.frames_integrated, r.frames_offered, r.frames_dropped, r.geometryFps(),
      pipeline::median(r.geometry_ms), percentile(r.geometry_ms, 0.95),
      r.geometry_ms.empty() ? 0.0 : *std::max_element(r.geometry_ms.begin(), r.geometry_ms.end()),
      r.keyframes_labelled, r.keyframeHz(), pipeline::median(r.labelling_ms),
      percentile(r.labelling_ms, 0.95), pipeline::median(r.label_latency_ms));
  return run;
}

nlohmann::json runJson(const PerceptionRun& run, double sensor_rate_hz) {
  const auto& r = run.realtime;
  return {
      {"model", run.description},
      {"cnn_threads", run.cnn_threads},
      {"offline_fps", run.offline_fps},
      {"offline", run.offline},
      {"offline_sequential_fps", run.sequential_fps},
      {"offline_maps_identical", run.maps_identical},
      {"sensor_rate_hz", sensor_rate_hz},
      {"realtime_geometry_fps", r.geometryFps()},
      {"realtime_geometry_ms_median", pipeline::median(r.geometry_ms)},
      {"realtime_geometry_ms_p95", percentile(r.geometry_ms, 0.95)},
      {"realtime_frames_dropped", r.frames_dropped},
      {"realtime_frames_offered", r.frames_offered},
      {"realtime_keyframe_hz", r.keyframeHz()},
      {"realtime_keyframes", r.keyframes_labelled},
      {"realtime_labelling_ms_median", pipeline::median(r.labelling_ms)},
      {"realtime_labelling_ms_p95", percentile(r.labelling_ms, 0.95)},
  };
}

/// The perception section of `config_path` (or the defaults), the flags that were given winning.
pipeline::MapConfig::Perception perceptionOf(const std::string& config_path,
                                             const BenchPipelineArgs& args, bool apply_flags) {
  pipeline::MapConfig::Perception perception;
  if (!config_path.empty()) perception = orFail(pipeline::loadMapConfig(config_path)).perception;
  if (!apply_flags) return perception;
  if (!args.model.empty()) perception.model = args.model;
  const auto given = [](const CLI::Option* o) { return o == nullptr || o->count() > 0; };
  if (config_path.empty() || given(args.image_width_opt)) {
    perception.image_width_px = args.image_width_px;
  }
  if (config_path.empty() || given(args.image_height_opt)) {
    perception.image_height_px = args.image_height_px;
  }
  if (config_path.empty() || given(args.cnn_threads_opt)) {
    perception.cnn_threads = args.cnn_threads;
  }
  return perception;
}

void runBenchPipeline(const BenchPipelineArgs& args) {
  map::MapOptions map_options;
  map_options.resolution_m = args.resolution_m;
  orFail(map_options.validate());
  if (args.threads < 1) fail(makeError("--threads {} must be >= 1", args.threads));
  auto source = orFail(io::openDataset(args.dataset));
  const FrameRange offline_range =
      orFail(pipeline::clipRange(orFail(parseFrameRange(args.frames)), source->size()));
  const FrameRange realtime_range =
      orFail(pipeline::clipRange(orFail(parseFrameRange(args.realtime_frames)), source->size()));
  const auto perception = perceptionOf(args.config_path, args, true);
  std::printf("machine: %s, %u hardware threads\n", cpuModelName().c_str(),
              std::thread::hardware_concurrency());
  std::printf("dataset: %s\nmap: %.3f m, octant rays, %d ray-casting thread(s)\n",
              source->description().c_str(), args.resolution_m, args.threads);

  io::CloudOptions cloud;  // full 640x480 clouds, depth 0.1..4 m
  map::IntegrationOptions integration;
  integration.threads = args.threads;
  integration.ray_subsampling = map::RaySubsampling::kPerEndpointOctant;

  // 1. Mapping only: geometry and color, frames decoded on the look-ahead thread.
  pipeline::GeometryMappingOptions geometry;
  geometry.frames = offline_range;
  geometry.cloud = cloud;
  geometry.integration = integration;
  map::VoxelMap geometry_map(map_options);
  const auto g = orFail(pipeline::mapGeometry(*source, geometry_map, geometry));
  const double mapping_ms = 1e3 * g.integrate_s / static_cast<double>(g.frames);
  const double mapping_fps = static_cast<double>(g.frames) / g.wall_s;
  std::printf(
      "\nmapping only: %zu frames in %.1f s (%.1f frames/s); integration %.1f ms/frame, "
      "decode + back-projection %.1f ms/frame (overlapped)\n",
      g.frames, g.wall_s, mapping_fps, mapping_ms, 1e3 * g.load_s / static_cast<double>(g.frames));

  // 2-3. Offline and real-time with the run's perception, then with the baseline's.
  const PerceptionRun run =
      measurePerception(*source, perception, map_options, geometry, args, realtime_range);
  nlohmann::json j = {
      {"machine", cpuModelName()},  {"hardware_threads", std::thread::hardware_concurrency()},
      {"dataset", args.dataset},    {"resolution_m", args.resolution_m},
      {"threads", args.threads},    {"mapping_ms_per_frame", mapping_ms},
      {"mapping_fps", mapping_fps},
  };
  j.update(runJson(run, args.sensor_rate_hz));
  if (!args.baseline_config_path.empty()) {
    const auto baseline_perception = perceptionOf(args.baseline_config_path, args, false);
    std::printf("\nbaseline (%s):", args.baseline_config_path.c_str());
    const PerceptionRun base = measurePerception(*source, baseline_perception, map_options,
                                                 geometry, args, realtime_range);
    const double offline_ratio = ratio(run.offline_fps, base.offline_fps);
    const double keyframe_ratio = ratio(run.realtime.keyframeHz(), base.realtime.keyframeHz());
    std::printf(
        "\nthis run vs the baseline: offline %.2fx (%.2f vs %.2f frames/s), real-time "
        "keyframes %.2fx (%.2f vs %.2f Hz)\n",
        offline_ratio, run.offline_fps, base.offline_fps, keyframe_ratio, run.realtime.keyframeHz(),
        base.realtime.keyframeHz());
    j["baseline"] = runJson(base, args.sensor_rate_hz);
    j["baseline"]["config"] = args.baseline_config_path;
    j["offline_fps_ratio"] = offline_ratio;
    j["realtime_keyframe_hz_ratio"] = keyframe_ratio;
  }
  std::printf("%s\n", j.dump().c_str());
}

}  // namespace

void registerPipelineBench(CLI::App& bench) {
  auto args = std::make_shared<BenchPipelineArgs>();
  CLI::App* cmd = bench.add_subcommand(
      "pipeline", "End-to-end frames/s: mapping only, offline (every frame segmented), real-time");
  cmd->add_option("dataset", args->dataset, "Dataset folder")->required();
  cmd->add_option("--frames", args->frames, "Frames A:B for mapping-only and offline")
      ->capture_default_str();
  cmd->add_option("--realtime-frames", args->realtime_frames, "Frames A:B for real-time")
      ->capture_default_str();
  cmd->add_option("--resolution", args->resolution_m, "Voxel size (m)")->capture_default_str();
  cmd->add_option("--threads", args->threads, "Ray-casting threads")->capture_default_str();
  cmd->add_option("--model", args->model,
                  "Segmentation model (default: as `sonomap map`, mosaic_r3_s4_scores)");
  args->image_width_opt =
      cmd->add_option("--image-width", args->image_width_px, "Segmentation image width")
          ->capture_default_str();
  args->image_height_opt =
      cmd->add_option("--image-height", args->image_height_px, "Segmentation image height")
          ->capture_default_str();
  cmd->add_option("--config", args->config_path,
                  "Take the perception settings from this `sonomap map` YAML config (e.g. an "
                  "older pipeline as the baseline); the flags above win when given")
      ->check(CLI::ExistingFile);
  cmd->add_option(
         "--baseline-config", args->baseline_config_path,
         "Also measure offline and real-time with this config's perception section "
         "(e.g. config/baseline-2026-12-17.yaml) in the same process, and print the ratios")
      ->check(CLI::ExistingFile);
  cmd->add_option("--rate", args->sensor_rate_hz, "Real-time sensor rate (Hz)")
      ->capture_default_str();
  cmd->add_option("--keyframe-interval", args->keyframe_interval,
                  "Real-time: a keyframe every N frames (when the worker is free)")
      ->capture_default_str();
  args->cnn_threads_opt = cmd->add_option("--cnn-threads", args->cnn_threads, "OpenCV DNN threads")
                              ->capture_default_str();
  cmd->add_flag("--skip-offline", args->skip_offline, "Skip the offline (every frame) pass");
  cmd->callback([args] { runBenchPipeline(*args); });
}

}  // namespace sonomap::app
