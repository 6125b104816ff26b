// `sonomap map`: integrate a dataset into a map (offline or real-time) and write it with its
// exports, acoustic report, mesh and renders; `sonomap info`: summarize a map file.

#include <cstdio>
#include <filesystem>
#include <functional>
#include <set>

#include "command.hpp"
#include "map_config_flags.hpp"
#include "map_run.hpp"
#include "progress.hpp"
#include "sonomap/io/frame_source.hpp"
#include "sonomap/map/map_file.hpp"
#include "sonomap/pipeline/checkpoint.hpp"
#include "sonomap/pipeline/mapping_session.hpp"
#include "sonomap/pipeline/output_folder.hpp"

namespace sonomap::app {
namespace {

namespace fs = std::filesystem;
using pipeline::MapConfig;

struct MapArgs {
  std::string dataset;
  std::string output_dir;
  bool resume = false;
  bool fresh = false;
  bool print_config = false;
  ConfigFlags config;
};

void printStage(const char* name, double total_s, std::size_t frames) {
  std::printf("  %-34s %9.2f s %10.1f ms/frame\n", name, total_s,
              frames ? 1e3 * total_s / static_cast<double>(frames) : 0.0);
}

void runMap(const MapArgs& args) {
  if (args.resume && args.fresh) {
    fail(makeError(
        "--resume and --fresh exclude each other (--resume continues the interrupted run, "
        "--fresh starts over)"));
  }
  const fs::path dir = args.output_dir;
  std::optional<std::pair<pipeline::CheckpointInfo, map::VoxelMap>> checkpoint;
  if (args.resume) checkpoint = orFail(pipeline::readCheckpoint(dir));
  MapConfig base;
  if (checkpoint)
    base = orFail(pipeline::parseMapConfig(checkpoint->first.config_yaml,
                                           (dir / pipeline::kCheckpointFile).string()));
  const MapConfig config = effectiveConfig(args.config, base);
  const std::string config_yaml = pipeline::mapConfigToYaml(config);
  if (args.print_config) {
    std::printf("%s", config_yaml.c_str());
    return;
  }
  if (checkpoint) {
    if (checkpoint->first.dataset != args.dataset) {
      fail(makeError("--resume: {} was written for dataset '{}', not '{}'",
                     (dir / pipeline::kCheckpointFile).string(), checkpoint->first.dataset,
                     args.dataset));
    }
    // Compared as configs, not as text: a checkpoint from an older release spells numbers
    // differently (0.050000000000000003 for 0.05).
    if (pipeline::mapConfigToYaml(base) != config_yaml) {
      fail(
          makeError("--resume: the options differ from the interrupted run's (its config is in "
                    "{}); resume without changing options",
                    (dir / pipeline::kCheckpointFile).string()));
    }
  }

  const FrameRange requested = orFail(parseFrameRange(config.input.frames));
  auto source = orFail(io::openDataset(args.dataset, config.input.bag));
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) fail(makeError("{}: cannot create output directory: {}", dir.string(), ec.message()));
  // Held until the process ends: a second run into the folder is refused, not mixed in.
  const auto lock = orFail(pipeline::OutputFolderLock::acquire(dir));
  if (!args.resume && !args.fresh && fs::exists(dir / pipeline::kCheckpointFile)) {
    fail(
        makeError("{} holds the checkpoint of an interrupted run: pass --resume to continue it, "
                  "or --fresh to start over",
                  (dir / pipeline::kCheckpointFile).string()));
  }
  if (!args.resume) {
    // An earlier run's report or renders must not end up beside this run's map.
    if (const std::size_t old = pipeline::removeOutputs(dir, mapOutputNames()); old > 0) {
      std::fprintf(stderr, "sonomap map: removed %zu output file(s) of an earlier run in %s\n", old,
                   dir.c_str());
    }
  }
  if (const std::size_t stale = pipeline::removeStaleTemporaries(dir); stale > 0) {
    std::fprintf(stderr, "sonomap map: removed %zu partial file(s) left by an interrupted write\n",
                 stale);
  }

  pipeline::SessionSetup setup;
  setup.output_dir = dir;
  setup.dataset = args.dataset;
  FrameRange range = requested;
  if (checkpoint) {
    range.first = checkpoint->first.next_position;
    setup.resume_map = std::move(checkpoint->second);
    setup.first_position = range.first;
    std::fprintf(stderr, "sonomap map: resuming at frame position %zu from %s\n", range.first,
                 (dir / checkpoint->first.map_file).c_str());
  }
  // Interrupted while writing its outputs: every frame is in the checkpoint, only the outputs
  // are left to write.
  const bool all_integrated = checkpoint && range.first >= std::min(requested.last, source->size());
  const FrameRange clipped = all_integrated ? FrameRange{range.first, range.first}
                                            : orFail(pipeline::clipRange(range, source->size()));
  const std::size_t frames_selected = clipped.last - clipped.first;

  std::fprintf(stderr, "sonomap map: %s\n", source->description().c_str());
  Progress progress(config.realtime.enabled ? "mapping (real-time)" : "mapping");
  setup.progress = [&](std::size_t done, std::size_t total) { progress.update(done, total); };
  setup.frames_expected = frames_selected;
  std::string warning;
  const auto session = orFail(pipeline::MappingSession::create(config, std::move(setup), &warning));
  if (!warning.empty()) std::fprintf(stderr, "sonomap map: warning: %s\n", warning.c_str());
  const auto& labeling = session->labeling();
  if (labeling) {
    std::fprintf(stderr, "sonomap map: labels from %s\n", labeling->description().c_str());
  } else if (!config.output.render_frames.empty()) {
    std::fprintf(stderr, "sonomap map: warning: render_frames needs labels from a model\n");
  }

  // The loop: the dataset's frames at the sensor rate (real time) or as fast as they are taken.
  double read_s = 0.0;
  if (!all_integrated) {
    orFail(pipeline::replay(*source, clipped, *session,
                            config.realtime.enabled ? config.realtime.sensor_rate_hz : 0.0,
                            &read_s));
  }
  const pipeline::SessionStats stats = orFail(session->finish());

  std::vector<std::pair<std::string, double>> stage_s;
  std::vector<std::string> notes;
  if (all_integrated) {
    notes.push_back("every frame was integrated before the interruption: outputs written only");
  } else if (stats.realtime) {
    const auto& live = stats.live;
    double geometry_s = 0.0;
    for (const double ms : live.geometry_ms) geometry_s += ms / 1e3;
    stage_s.emplace_back("geometry (back-projection + map)", geometry_s);
    notes.push_back(fmt::format(
        "real-time: {} of {} frames integrated ({} dropped by the queue), geometry median {:.1f} "
        "ms/frame, {:.1f} frames/s; {} keyframes labelled ({:.2f} Hz, median latency {:.0f} ms)",
        live.frames_integrated, live.frames_offered, live.frames_dropped,
        pipeline::median(live.geometry_ms), live.geometryFps(), live.keyframes_labelled,
        live.keyframeHz(), pipeline::median(live.label_latency_ms)));
  } else {
    const auto& offline = stats.offline;
    if (offline.frames_without_points > 0) {
      notes.push_back(fmt::format("{} of {} frames had no valid depth in range",
                                  offline.frames_without_points, offline.frames));
    }
    stage_s.emplace_back("load (decode + back-projection)", read_s + offline.load_s);
    stage_s.emplace_back("integration (ray casting)", offline.integrate_s);
    notes.push_back(fmt::format(
        "points {} (invalid depth {}, out of depth range {}, non-finite {})", offline.points,
        offline.invalid_depth, offline.out_of_depth_range, offline.skipped_nonfinite));
  }

  const auto outputs = orFail(session->writeOutputs(dir));
  for (const auto& warning_text : outputs.warnings) {
    std::fprintf(stderr, "sonomap map: warning: %s\n", warning_text.c_str());
  }
  const map::VoxelMap& m = session->map();
  const std::size_t frames_integrated = stats.frames_integrated;
  const std::size_t points = stats.points;
  const double wall_s = stats.wall_s;

  const map::MapStats s = m.stats();
  std::printf("\nmapped %zu of %zu frames (%zu points) in %.2f s: %.1f frames/s\n",
              frames_integrated, frames_selected, points, wall_s,
              wall_s > 0 ? static_cast<double>(frames_integrated) / wall_s : 0.0);
  for (const auto& note : notes) std::printf("%s\n", note.c_str());
  std::printf("stages (per integrated frame; load and labels overlap the integration):\n");
  for (const auto& [name, seconds] : stage_s) printStage(name.c_str(), seconds, frames_integrated);
  if (labeling && labeling->frames() > 0) {
    const auto t = labeling->totals();
    const std::size_t n = labeling->frames();
    std::printf("  perception on %zu frames:\n", n);
    printStage("  projection (eq. 1)", t.projection_ms / 1e3, n);
    printStage("  hole filling", t.hole_filling_ms / 1e3, n);
    printStage("  CNN + categories", t.cnn_ms / 1e3, n);
    printStage("  dense CRF", t.crf_ms / 1e3, n);
    printStage("  labels to points", t.labeling_ms / 1e3, n);
  }
  for (const auto& [name, seconds] : outputs.seconds) {
    std::printf("  %-34s %9.2f s\n", ("write " + name).c_str(), seconds);
  }
  std::printf(
      "map: %zu occupied, %zu free voxels at %.3f m, %.1f MiB; peak process memory %.0f "
      "MiB\n",
      s.occupied_voxels, s.free_voxels, m.resolution_m(),
      static_cast<double>(s.memory_bytes) / (1024.0 * 1024.0),
      static_cast<double>(peakResidentBytes()) / (1024.0 * 1024.0));
  if (outputs.report) {
    const auto& r = *outputs.report;
    std::printf("acoustics: volume %.1f m^3, surface %.1f m^2, RT60 (Sabine) at 1 kHz %.2f s\n",
                r.volume.volume_m3, r.surface_area_m2,
                r.reverberation.rt60_sabine_s.size() > 3 ? r.reverberation.rt60_sabine_s[3] : 0.0);
  }
  std::string files;
  for (const auto& f : outputs.files) files += (files.empty() ? "" : ", ") + f;
  if (labeling) {
    for (const auto& f : labeling->figuresWritten()) files += ", " + f;
    // A frame number that was not mapped (or does not exist) would otherwise pass unnoticed.
    for (const std::size_t index : config.output.render_frames) {
      const std::string name = fmt::format("frame_{:06d}.png", index);
      if (!fs::exists(dir / "frames" / name)) {
        std::fprintf(stderr,
                     "sonomap map: warning: render_frames %zu: no frame with that number was "
                     "mapped (frame numbers as in the dataset's file names, within --frames)\n",
                     index);
      }
    }
  }
  std::printf("wrote %s/{%s}\n", dir.c_str(), files.c_str());
}

void runInfo(const std::string& path) {
  const map::VoxelMap m = orFail(map::loadMap(path));
  const map::MapStats s = m.stats();
  std::printf("%s\n", path.c_str());
  std::printf("resolution      %.4f m\n", m.resolution_m());
  const auto& o = m.options().occupancy;
  std::printf("occupancy model hit %.3f, miss %.3f, clamp %.4f..%.4f, threshold %.3f\n", o.prob_hit,
              o.prob_miss, o.clamp_min, o.clamp_max, o.occupancy_threshold);
  if (const auto b = m.occupiedBounds()) {
    const Eigen::Vector3d size = b->max_m - b->min_m;
    std::printf(
        "bounds          [%.3f, %.3f, %.3f] .. [%.3f, %.3f, %.3f] m (%.2f x %.2f x %.2f m)\n",
        b->min_m.x(), b->min_m.y(), b->min_m.z(), b->max_m.x(), b->max_m.y(), b->max_m.z(),
        size.x(), size.y(), size.z());
  } else {
    std::printf("bounds          (no occupied voxels)\n");
  }
  std::printf("voxels          %zu observed: %zu occupied, %zu free; %zu with color/material\n",
              s.observed_voxels, s.occupied_voxels, s.free_voxels, s.attribute_voxels);
  std::printf("memory          %.2f MiB in %zu blocks (%.1f bytes per occupied voxel)\n",
              static_cast<double>(s.memory_bytes) / (1024.0 * 1024.0), s.blocks,
              s.occupied_voxels
                  ? static_cast<double>(s.memory_bytes) / static_cast<double>(s.occupied_voxels)
                  : 0.0);
  std::array<std::size_t, kNumCategories + 1> counts{};
  std::array<double, kNumCategories + 1> confidence{};
  m.forEachOccupied([&](const map::VoxelView& v) {
    const std::uint8_t mat = v.material();
    const int bin = mat < kNumCategories ? mat : kNumCategories;
    ++counts[bin];
    confidence[bin] += v.confidence();
  });
  std::printf("materials (occupied voxels by histogram arg-max):\n");
  for (int i = 0; i <= kNumCategories; ++i) {
    if (counts[i] == 0) continue;
    const bool known = i < kNumCategories;
    std::printf("  %-12s %-12s %9zu voxels (%5.1f%%)",
                known ? std::string(kCategoryNames[i]).c_str() : "unknown",
                known ? std::string(kCategoryDefaultMaterial[i]).c_str() : "-", counts[i],
                100.0 * static_cast<double>(counts[i]) / static_cast<double>(s.occupied_voxels));
    if (known)
      std::printf("  mean confidence %.2f", confidence[i] / static_cast<double>(counts[i]));
    std::printf("\n");
  }
}

}  // namespace

void registerMapCommands(CLI::App& app) {
  auto args = std::make_shared<MapArgs>();
  CLI::App* cmd = app.add_subcommand(
      "map",
      "Integrate an RGB-D dataset (7-Scenes or TUM layout) into a map with materials, and write "
      "the map, its exports, the acoustic report, a mesh and renders");
  cmd->add_option("dataset", args->dataset,
                  "Dataset folder (7-Scenes or TUM RGB-D layout) or synthetic:office[:N]")
      ->required();
  cmd->add_option("-o,--output", args->output_dir, "Output folder (created if needed)")->required();
  cmd->add_flag("--resume", args->resume,
                "Continue an interrupted run from the checkpoint in the output folder");
  cmd->add_flag("--fresh", args->fresh, "Start over even if the output folder holds a checkpoint");
  cmd->add_flag("--print-config", args->print_config,
                "Print the effective config as YAML and exit");
  addMapConfigOptions(cmd, args->config);
  cmd->callback([args] { runMap(*args); });

  auto path = std::make_shared<std::string>();
  CLI::App* info_cmd = app.add_subcommand(
      "info", "Print a map file's resolution, bounds, voxels, memory, materials");
  info_cmd->add_option("map", *path, "Map file (.smap)")->required();
  info_cmd->callback([path] { runInfo(*path); });
}

}  // namespace sonomap::app
