// `sonomap demo`: the embedded default that needs nothing outside the repository. A synthetic
// office shaped like the paper's test room is rendered as an RGB-D sequence along a robot path,
// mapped with ground-truth categories, checked against the scene's ground truth, and analysed
// acoustically.

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "command.hpp"
#include "map_run.hpp"
#include "progress.hpp"
#include "sonomap/acoustics/room_acoustics.hpp"
#include "sonomap/io/synthetic_scene.hpp"
#include "sonomap/pipeline/geometry_mapping.hpp"

namespace sonomap::app {
namespace {

struct DemoArgs {
  std::string output_dir = "demo-out";
  int frames = 120;
  double resolution_m = 0.05;
  int stride_px = 2;
  int threads = 2;
  double pitch_deg = 60.0;
  std::string model;  // empty: ground-truth labels
  bool no_renders = false;
};

struct Accuracy {
  std::size_t evaluated = 0;
  std::size_t correct = 0;
  std::size_t unlabeled = 0;
};

// Voxel material vs the category of the nearest scene surface (within one voxel size).
Accuracy materialAccuracy(const map::VoxelMap& m, const io::SyntheticScene& scene) {
  Accuracy a;
  m.forEachOccupied([&](const map::VoxelView& v) {
    const auto truth = scene.categoryAt(m.centerOf(v.key), m.resolution_m());
    if (!truth) return;
    const std::uint8_t material = v.material();
    if (material == kUnknownLabel) {
      ++a.unlabeled;
      return;
    }
    ++a.evaluated;
    a.correct += material == *truth ? 1 : 0;
  });
  return a;
}

// Closed-form RT60 of the scene: its exact surface areas per category and air volume.
acoustics::ReverberationResult groundTruthReverberation(
    const io::SyntheticScene& scene, const acoustics::MaterialDatabase& db,
    const acoustics::MaterialAssignment& assignment) {
  const auto areas = scene.surfaceAreaByCategory();
  std::vector<acoustics::MaterialArea> surfaces;
  for (int c = 0; c < kNumCategories; ++c) {
    if (areas[c] <= 0.0) continue;
    const acoustics::Material* material = db.find(assignment.material_names[c]);
    if (material == nullptr)
      fail(makeError("material '{}' missing from the database", assignment.material_names[c]));
    surfaces.push_back({material->name, areas[c], material->analysisAbsorption()});
  }
  return orFail(acoustics::computeReverberation(scene.interiorVolume_m3(), surfaces));
}

double relativeError(double estimate, double truth) { return (estimate - truth) / truth; }

const char* volumeMethodText(acoustics::VolumeMethod method) {
  switch (method) {
    case acoustics::VolumeMethod::kEnclosed:
      return "enclosed interior";
    case acoustics::VolumeMethod::kEnvelope:
      return "envelope of floor, ceiling and walls: the scan is not closed";
    case acoustics::VolumeMethod::kObservedFree:
      break;
  }
  return "observed free space: the room is not observed closed";
}

// Volume and surface area against the scene's closed forms (air volume, exposed area).
void printGeometryErrors(const acoustics::RoomAcousticsReport& report,
                         const io::SyntheticScene& scene) {
  const double volume_m3 = scene.interiorVolume_m3(), area_m2 = scene.totalSurfaceArea_m2();
  std::printf("volume: %.1f m^3 estimated (%s), %.1f m^3 true air volume: error %+.1f%%\n",
              report.volume.volume_m3, volumeMethodText(report.volume.method), volume_m3,
              100.0 * relativeError(report.volume.volume_m3, volume_m3));
  std::printf(
      "surface area: %.1f m^2 estimated (%.1f observed + %.1f inferred), %.1f m^2 true: error "
      "%+.1f%%\n",
      report.surface_area_m2, report.observed_area_m2, report.inferred_area_m2, area_m2,
      100.0 * relativeError(report.surface_area_m2, area_m2));
  if (report.volume.method == acoustics::VolumeMethod::kObservedFree)
    std::printf("envelope: %s\n", report.envelope_status.c_str());
}

// Area per category: the report's (observed + inferred) against the scene's exposed areas.
void printCategoryAreas(const acoustics::RoomAcousticsReport& report,
                        const io::SyntheticScene& scene,
                        const acoustics::MaterialAssignment& assignment) {
  const auto truth = scene.surfaceAreaByCategory();
  std::printf("\n%-12s %-12s %10s %10s %10s %10s %8s\n", "category", "material", "observed",
              "inferred", "estimated", "true m^2", "error");
  for (int c = 0; c < kNumCategories; ++c) {
    const std::string& name = assignment.material_names[c];
    const auto row =
        std::find_if(report.materials.begin(), report.materials.end(),
                     [&](const acoustics::MaterialReport& m) { return m.name == name; });
    if (row == report.materials.end() && truth[c] <= 0.0) continue;
    // A material shared by several categories is one report row: compare it once, at its first.
    if (row != report.materials.end() && row->categories.front() != c) continue;
    double true_m2 = 0.0;
    if (row == report.materials.end()) {
      true_m2 = truth[c];
    } else {
      for (const auto k : row->categories) true_m2 += truth[k];
    }
    const double observed = row == report.materials.end() ? 0.0 : row->observed_area_m2;
    const double inferred = row == report.materials.end() ? 0.0 : row->inferred_area_m2;
    std::printf("%-12s %-12s %10.2f %10.2f %10.2f %10.2f %+7.1f%%\n",
                std::string(categoryName(static_cast<std::uint8_t>(c))).c_str(), name.c_str(),
                observed, inferred, observed + inferred, true_m2,
                true_m2 > 0.0 ? 100.0 * relativeError(observed + inferred, true_m2) : 0.0);
  }
}

void printReverberationErrors(const acoustics::ReverberationResult& est,
                              const acoustics::ReverberationResult& truth) {
  std::printf("\n%-8s %14s %14s %9s %14s %14s %9s\n", "band Hz", "RT60 Sabine s", "closed form s",
              "error", "RT60 Eyring s", "closed form s", "error");
  double worst_sabine = 0.0, worst_eyring = 0.0;
  for (std::size_t b = 0; b < truth.bands_hz.size(); ++b) {
    const double sabine = relativeError(est.rt60_sabine_s[b], truth.rt60_sabine_s[b]);
    const double eyring = relativeError(est.rt60_eyring_s[b], truth.rt60_eyring_s[b]);
    worst_sabine = std::max(worst_sabine, std::abs(sabine));
    worst_eyring = std::max(worst_eyring, std::abs(eyring));
    std::printf("%-8.0f %14.3f %14.3f %8.1f%% %14.3f %14.3f %8.1f%%\n", truth.bands_hz[b],
                est.rt60_sabine_s[b], truth.rt60_sabine_s[b], 100.0 * sabine, est.rt60_eyring_s[b],
                truth.rt60_eyring_s[b], 100.0 * eyring);
  }
  std::printf("largest Sabine RT60 error: %.1f%%\n", 100.0 * worst_sabine);
  std::printf("largest Eyring RT60 error: %.1f%%\n", 100.0 * worst_eyring);
}

void runDemo(const DemoArgs& args) {
  if (args.frames < 1) fail(makeError("--frames {} must be >= 1", args.frames));
  if (args.stride_px < 1) fail(makeError("--stride {} must be >= 1", args.stride_px));
  // The same range as `sonomap map --threads` (map.threads).
  if (args.threads < 1 || args.threads > 256)
    fail(makeError("--threads {} must be in [1, 256]", args.threads));
  if (!std::isfinite(args.pitch_deg))
    fail(makeError("--tilt {} must be a finite angle (degrees)", args.pitch_deg));
  map::MapOptions map_options;
  map_options.resolution_m = args.resolution_m;
  orFail(map_options.validate());
  std::error_code ec;
  std::filesystem::create_directories(args.output_dir, ec);
  if (ec) fail(makeError("{}: cannot create output directory: {}", args.output_dir, ec.message()));

  io::SyntheticScene scene = io::makeOfficeScene();
  // Two laps with a wide tilt so the floor and ceiling near the path are seen too; what stays
  // unseen (the floor under the robot's circle, parts of the ceiling) the envelope closes.
  io::RobotPathOptions path_options;
  path_options.pitch_amplitude_deg = args.pitch_deg;
  path_options.loops = 2.0;
  path_options.pitch_cycles = 7.0;
  std::vector<Transform> path =
      io::makeRobotPath(scene, static_cast<std::size_t>(args.frames), path_options);
  const io::SyntheticSource source(scene, std::move(path));
  std::printf("sonomap demo: %s\n", source.description().c_str());
  pipeline::MapConfig::Perception perception;
  perception.model = args.model;
  std::shared_ptr<PerceptionLabeling> labeling;
  if (!args.model.empty()) labeling = orFail(createLabeling(perception, "sonomap demo"));
  std::printf("  room 6.7 x 6.8 x 2.5 m, camera 1.08 m above the floor, labels from %s\n",
              labeling ? labeling->description().c_str() : "the ground truth");

  pipeline::GeometryMappingOptions options;
  options.cloud.stride_px = args.stride_px;
  options.cloud.max_depth_m = 10.0;  // the whole room is in range of the synthetic sensor
  options.integration.threads = args.threads;
  options.integration.ray_subsampling = map::RaySubsampling::kPerEndpointOctant;
  if (labeling) options.labeler = labeling->labeler();
  map::VoxelMap m(map_options);
  Progress progress("mapping");
  const auto stats =
      orFail(pipeline::mapGeometry(source, m, options, [&](std::size_t done, std::size_t total) {
        progress.update(done, total);
      }));

  const std::filesystem::path dir = args.output_dir;
  pipeline::MapConfig::Output output;
  output.render_map = !args.no_renders;
  const MapOutputs outputs = orFail(writeMapOutputs(m, output, dir));
  if (!outputs.report) fail(makeError("{}", outputs.warnings.front()));
  const acoustics::RoomAcousticsReport& report = *outputs.report;
  const auto db = orFail(acoustics::MaterialDatabase::loadDefault());
  const auto assignment = acoustics::MaterialAssignment::paperDefault();
  const auto truth = groundTruthReverberation(scene, db, assignment);

  const map::MapStats s = m.stats();
  const Accuracy accuracy = materialAccuracy(m, scene);
  std::printf(
      "\nmapped %zu frames (%zu points) in %.1f s: %zu occupied, %zu free voxels at %.2f m\n",
      stats.frames, stats.points, stats.wall_s, s.occupied_voxels, s.free_voxels, m.resolution_m());
  std::printf(
      "voxel material accuracy vs ground truth: %.2f%% (%zu of %zu labelled voxels; %zu "
      "unlabelled)\n",
      accuracy.evaluated
          ? 100.0 * static_cast<double>(accuracy.correct) / static_cast<double>(accuracy.evaluated)
          : 0.0,
      accuracy.correct, accuracy.evaluated, accuracy.unlabeled);
  printGeometryErrors(report, scene);
  printCategoryAreas(report, scene, assignment);
  printReverberationErrors(report.reverberation, truth);
  std::string files;
  for (const auto& f : outputs.files) files += (files.empty() ? "" : ", ") + f;
  std::printf("\nwrote %s/{%s}\n", args.output_dir.c_str(), files.c_str());
}

}  // namespace

void registerDemoCommand(CLI::App& app) {
  auto args = std::make_shared<DemoArgs>();
  CLI::App* cmd =
      app.add_subcommand("demo", "Map a synthetic office (built in, no data needed) and check it");
  cmd->add_option("-o,--output", args->output_dir, "Output folder")->capture_default_str();
  cmd->add_option("--frames", args->frames, "Frames along the robot path")->capture_default_str();
  cmd->add_option("--resolution", args->resolution_m, "Voxel size in metres")
      ->capture_default_str();
  cmd->add_option("--stride", args->stride_px, "Keep every K-th pixel")->capture_default_str();
  cmd->add_option("--threads", args->threads, "Ray-casting threads")->capture_default_str();
  cmd->add_option("--tilt", args->pitch_deg, "Camera tilt amplitude along the path (deg)")
      ->capture_default_str();
  cmd->add_option("--model", args->model,
                  "Label with this segmentation model (see `sonomap models list`) instead of the "
                  "ground truth; a network trained on photographs says little about flat-shaded "
                  "renders");
  cmd->add_flag("--no-renders", args->no_renders, "Skip the PNG renders of the map");
  cmd->callback([args] { runDemo(*args); });
}

}  // namespace sonomap::app
