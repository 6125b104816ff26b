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
  std::string config_path;  ///< perception section of a `sonomap map` YAML config (a baseline)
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
  pipeline::MapConfig::Perception perception;
  if (!args.config_path.empty())
    perception = orFail(pipeline::loadMapConfig(args.config_path)).perception;
  if (!args.model.empty()) perception.model = args.model;
  const auto given = [](const CLI::Option* o) { return o == nullptr || o->count() > 0; };
  if (args.config_path.empty() || given(args.image_width_opt)) {
    perception.image_width_px = args.image_width_px;
  }
  if (args.config_path.empty() || given(args.image_height_opt)) {
    perception.image_height_px = args.image_height_px;
  }
  if (args.config_path.empty() || given(args.cnn_threads_opt)) {
    perception.cnn_threads = args.cnn_threads;
  }
  const auto labeling = orFail(createLabeling(perception, "sonomap bench pipeline"));
  if (!labeling) fail(makeError("bench pipeline needs a segmentation model (--model)"));
  std::printf("machine: %s, %u hardware threads\n", cpuModelName().c_str(),
              std::thread::hardware_concurrency());
  std::printf("dataset: %s\nlabels: %s\nmap: %.3f m, octant rays, %d ray-casting thread(s)\n",
              source->description().c_str(), labeling->description().c_str(), args.resolution_m,
              args.threads);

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

  // 2. Offline: every frame segmented (on the loading thread, overlapping ray casting).
  double offline_fps = 0.0;
  nlohmann::json offline_json = nullptr;
  if (!args.skip_offline) {
    pipeline::GeometryMappingOptions offline = geometry;
    offline.labeler = labeling->labeler();
    map::VoxelMap offline_map(map_options);
    const auto before = labeling->totals();
    const std::size_t frames_before = labeling->frames();
    const auto o = orFail(pipeline::mapGeometry(*source, offline_map, offline));
    offline_fps = static_cast<double>(o.frames) / o.wall_s;
    const auto t = labeling->totals();
    const double n = static_cast<double>(labeling->frames() - frames_before);
    offline_json = {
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
        o.frames, o.wall_s, offline_fps, offline_json["projection_ms"].get<double>(),
        offline_json["hole_filling_ms"].get<double>(), offline_json["cnn_ms"].get<double>(),
        offline_json["crf_ms"].get<double>(), offline_json["labels_to_points_ms"].get<double>(),
        offline_json["integration_ms"].get<double>());
  }

  // 3. Real-time: frames preloaded (a camera driver delivers decoded frames), paced at the sensor
  // rate; geometry of every frame, keyframes to the segmentation worker.
  pipeline::RealtimeOptions realtime;
  realtime.frames = realtime_range;
  realtime.cloud = cloud;
  realtime.integration = integration;
  realtime.labeler = labeling->labeler();
  realtime.keyframes = {args.keyframe_interval, 0.0, 0.0};
  realtime.sensor_rate_hz = args.sensor_rate_hz;
  realtime.preload = true;
  map::VoxelMap realtime_map(map_options);
  const auto r = orFail(pipeline::mapRealtime(*source, realtime_map, realtime));
  const double geometry_median = pipeline::median(r.geometry_ms);
  const double geometry_p95 = percentile(r.geometry_ms, 0.95);
  const double labelling_median = pipeline::median(r.labelling_ms);
  const double labelling_p95 = percentile(r.labelling_ms, 0.95);
  std::printf(
      "real-time at %.0f Hz: %zu of %zu frames integrated (%zu dropped), %.1f frames/s; geometry "
      "(back-projection + map) median %.1f ms, p95 %.1f ms, max %.1f ms per frame; %zu keyframes "
      "labelled at %.2f Hz (labelling median %.0f ms, p95 %.0f ms, latency median %.0f ms)\n",
      args.sensor_rate_hz, r.frames_integrated, r.frames_offered, r.frames_dropped, r.geometryFps(),
      geometry_median, geometry_p95,
      r.geometry_ms.empty() ? 0.0 : *std::max_element(r.geometry_ms.begin(), r.geometry_ms.end()),
      r.keyframes_labelled, r.keyframeHz(), labelling_median, labelling_p95,
      pipeline::median(r.label_latency_ms));

  nlohmann::json j = {
      {"machine", cpuModelName()},
      {"hardware_threads", std::thread::hardware_concurrency()},
      {"dataset", args.dataset},
      {"model", labeling->description()},
      {"resolution_m", args.resolution_m},
      {"threads", args.threads},
      {"cnn_threads", args.cnn_threads},
      {"mapping_ms_per_frame", mapping_ms},
      {"mapping_fps", mapping_fps},
      {"offline_fps", offline_fps},
      {"offline", offline_json},
      {"sensor_rate_hz", args.sensor_rate_hz},
      {"realtime_geometry_fps", r.geometryFps()},
      {"realtime_geometry_ms_median", geometry_median},
      {"realtime_geometry_ms_p95", geometry_p95},
      {"realtime_frames_dropped", r.frames_dropped},
      {"realtime_frames_offered", r.frames_offered},
      {"realtime_keyframe_hz", r.keyframeHz()},
      {"realtime_keyframes", r.keyframes_labelled},
      {"realtime_labelling_ms_median", labelling_median},
      {"realtime_labelling_ms_p95", labelling_p95},
  };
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
