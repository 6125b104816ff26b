// `sonomap acoustics`: the room acoustics a map implies (areas per material, volume, RT60);
// `sonomap voxelize`: a map from a triangle mesh with materials;
// `sonomap bench acoustics`: timing of the analysis on a furnished room at 2 cm.

#include <array>
#include <chrono>
#include <cstdio>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "bench_scenes.hpp"
#include "command.hpp"
#include "material_options.hpp"
#include "sonomap/acoustics/room_acoustics.hpp"
#include "sonomap/core/atomic_file.hpp"
#include "sonomap/export/mesh_export.hpp"
#include "sonomap/export/mesh_io.hpp"
#include "sonomap/export/mesh_voxelize.hpp"
#include "sonomap/map/map_file.hpp"

namespace sonomap::app {
namespace {

struct AcousticsArgs {
  std::string map_path;
  MaterialArgs materials;
  bool json = false;
  double temperature_c = 20.0;
  double humidity_percent = 50.0;
  double pressure_kpa = 101.325;
  bool no_air = false;
  bool no_envelope = false;
  bool no_object_completion = false;
  std::string unknown_material;
  std::string mesh_path;
  std::string report_path;
};

void runAcoustics(const AcousticsArgs& args) {
  std::vector<PathArgument> inputs = materialInputs(args.materials);
  inputs.push_back({"<map>", args.map_path});
  std::vector<PathArgument> outputs = {{"--report", args.report_path}, {"--mesh", args.mesh_path}};
  if (const std::filesystem::path mesh(args.mesh_path); mesh.extension() == ".obj") {
    // writeObj's companions (mesh_export.hpp).
    outputs.push_back(
        {"the .mtl of --mesh", std::filesystem::path(mesh).replace_extension(".mtl")});
    outputs.push_back({"the .materials.json of --mesh",
                       std::filesystem::path(mesh).replace_extension(".materials.json")});
  }
  orFail(checkOutputsSpareInputs(inputs, outputs));
  const auto [db, assignment] = loadMaterials(args.materials);
  const map::VoxelMap m = orFail(map::loadMap(args.map_path));
  checkAssignmentCovers(args.materials, db, assignment, mapCategories(m), args.map_path);
  acoustics::RoomAcousticsOptions o;
  o.reverberation.atmosphere = {args.temperature_c, args.humidity_percent, args.pressure_kpa};
  o.reverberation.air_absorption = !args.no_air;
  o.unknown_material = args.unknown_material;
  o.envelope.enabled = !args.no_envelope;
  o.envelope.complete_objects = !args.no_object_completion;
  if (Status s = o.reverberation.atmosphere.validate(); !s) fail(s.error());
  const auto report = orFail(acoustics::analyzeRoom(m, db, assignment, o));
  if (!args.report_path.empty()) orFail(acoustics::writeReportJson(report, args.report_path));
  if (!args.mesh_path.empty()) {
    const auto mesh = orFail(exporting::extractSurfaceMesh(m, assignment));
    orFail(exporting::writeSurfaceMesh(mesh, db, args.mesh_path));
    std::fprintf(stderr, "wrote %s (%zu quads from %zu voxel faces)\n", args.mesh_path.c_str(),
                 mesh.quadCount(), mesh.voxel_faces);
  }
  if (args.json) {
    std::printf("%s\n", acoustics::reportToJson(report).c_str());
  } else {
    std::printf("%s: %s", args.map_path.c_str(), acoustics::reportToText(report).c_str());
  }
}

struct VoxelizeArgs {
  std::string mesh_path;
  std::string output;
  MaterialArgs materials;
  double resolution_m = 0.05;
  double scale_m_per_unit = 1.0;
  std::string default_material;
  std::vector<double> seed;
  bool outside_free = false;
  bool no_fill = false;
};

void runVoxelize(const VoxelizeArgs& args) {
  std::vector<PathArgument> inputs = materialInputs(args.materials);
  inputs.push_back({"<mesh>", args.mesh_path});
  orFail(checkOutputsSpareInputs(inputs, {{"-o", args.output}}));
  const auto [db, assignment] = loadMaterials(args.materials);
  const auto mesh = orFail(exporting::readMesh(args.mesh_path));
  exporting::VoxelizeOptions o;
  o.resolution_m = args.resolution_m;
  o.scale_m_per_unit = args.scale_m_per_unit;
  o.default_material = args.default_material;
  o.outside_free = args.outside_free;
  o.fill_interior = !args.no_fill;
  if (!args.seed.empty()) {
    if (args.seed.size() != 3) fail(makeError("--seed needs 3 values x y z (metres)"));
    o.seed_W = Eigen::Vector3d(args.seed[0], args.seed[1], args.seed[2]);
  }
  const auto result = orFail(exporting::voxelizeMesh(mesh, assignment, o));
  // The same check as `sonomap acoustics` on the map this writes, before writing it.
  std::array<bool, kNumCategories> used{};
  for (const auto& [name, category] : result.stats.material_categories)
    if (category < kNumCategories) used[category] = true;
  checkAssignmentCovers(args.materials, db, assignment, used, args.mesh_path);
  orFail(map::saveMap(result.map, args.output));
  const auto& s = result.stats;
  std::printf(
      "%s: %zu triangles (%zu degenerate) -> %zu occupied, %zu interior free voxels at %g m "
      "(%zu enclosed components)\n",
      args.mesh_path.c_str(), s.triangles, s.degenerate_triangles, s.occupied_voxels,
      s.interior_voxels, args.resolution_m, s.enclosed_components);
  for (const auto& [name, category] : s.material_categories) {
    std::printf(
        "  material '%s' -> category %s (%s)\n", name.c_str(),
        std::string(categoryName(category)).c_str(),
        category < kNumCategories ? assignment.material_names[category].c_str() : "unknown");
  }
  std::printf("wrote %s\n", args.output.c_str());
}

void runBench(double res, int repeat) {
  using Clock = std::chrono::steady_clock;
  const auto seconds = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  };
  auto t0 = Clock::now();
  const map::VoxelMap m = furnishedRoom(res);
  const double build_s = seconds(t0, Clock::now());
  const auto db = orFail(acoustics::MaterialDatabase::loadDefault());
  const auto assignment = acoustics::MaterialAssignment::paperDefault();
  double best_grid = 1e9, best_surf = 1e9, best_vol = 1e9, best_total = 1e9, best_mesh = 1e9;
  acoustics::RoomAcousticsReport report;
  std::size_t quads = 0;
  for (int i = 0; i < repeat; ++i) {
    const auto a = Clock::now();
    auto grid = orFail(acoustics::OccupancyGrid::build(m));
    const auto b = Clock::now();
    const auto surf = acoustics::analyzeSurfaces(grid);
    const auto c = Clock::now();
    const auto vol = acoustics::analyzeVolume(grid);
    const auto d = Clock::now();
    report = orFail(acoustics::analyzeRoom(surf, vol, db, assignment));
    const auto e = Clock::now();
    const auto mesh = orFail(exporting::extractSurfaceMesh(m, assignment));
    const auto f = Clock::now();
    quads = mesh.quadCount();
    best_grid = std::min(best_grid, seconds(a, b));
    best_surf = std::min(best_surf, seconds(b, c));
    best_vol = std::min(best_vol, seconds(c, d));
    best_total = std::min(best_total, seconds(a, e));
    best_mesh = std::min(best_mesh, seconds(e, f));
  }
  const auto stats = m.stats();
  std::printf(
      "scene: furnished 6.7 x 6.8 x 2.5 m room at %g m: %zu observed voxels (%zu occupied), built "
      "in %.2f s\n",
      res, stats.observed_voxels, stats.occupied_voxels, build_s);
  std::printf(
      "analysis (best of %d): grid %.3f s, surfaces %.3f s (%zu voxels), volume %.3f s, total %.3f "
      "s\n",
      repeat, best_grid, best_surf, report.surface_voxels, best_vol, best_total);
  std::printf("result: %.2f m3, %.2f m2, RT60 Sabine 500 Hz %.2f s, Eyring %.2f s\n",
              report.volume.volume_m3, report.surface_area_m2,
              report.reverberation.rt60_sabine_s[2], report.reverberation.rt60_eyring_s[2]);
  std::printf("mesh export: %.3f s, %zu quads\n", best_mesh, quads);
  nlohmann::json j = {{"benchmark", "acoustics"},
                      {"resolution_m", res},
                      {"observed_voxels", stats.observed_voxels},
                      {"surface_voxels", report.surface_voxels},
                      {"analysis_s", best_total},
                      {"grid_s", best_grid},
                      {"surfaces_s", best_surf},
                      {"volume_s", best_vol},
                      {"mesh_s", best_mesh},
                      {"quads", quads},
                      {"volume_m3", report.volume.volume_m3},
                      {"surface_area_m2", report.surface_area_m2},
                      {"target_s", 1.0},
                      {"within_target", best_total < 1.0}};
  std::printf("%s\n", j.dump().c_str());
}

}  // namespace

void registerAcousticsCommands(CLI::App& app) {
  auto acoustics_args = std::make_shared<AcousticsArgs>();
  CLI::App* a = app.add_subcommand(
      "acoustics", "Room acoustics of a map: area per material, volume, RT60 per band");
  a->add_option("map", acoustics_args->map_path, "Map file (.smap)")->required();
  a->add_flag("--json", acoustics_args->json, "Print one JSON object");
  addMaterialOptions(*a, acoustics_args->materials);
  a->add_option("--temperature", acoustics_args->temperature_c, "Air temperature, C (default 20)");
  a->add_option("--humidity", acoustics_args->humidity_percent,
                "Relative humidity, % (default 50)");
  a->add_option("--pressure", acoustics_args->pressure_kpa, "Air pressure, kPa (default 101.325)");
  a->add_flag("--no-air", acoustics_args->no_air, "Leave out air absorption");
  a->add_flag("--no-envelope", acoustics_args->no_envelope,
              "Do not close a scan that is not closed with its envelope (floor, ceiling, walls): "
              "use the observed free volume and the observed surfaces");
  a->add_flag("--no-object-completion", acoustics_args->no_object_completion,
              "With the envelope, leave the furniture as seen (do not complete the hidden part "
              "of a seat or table top within the extent seen of it)");
  a->add_option("--unknown-material", acoustics_args->unknown_material,
                "Material of surfaces without a category (default: the mean of the known ones)");
  a->add_option("--mesh", acoustics_args->mesh_path,
                "Also write the surface mesh (.obj + .mtl + .materials.json, .gltf, .glb)");
  a->add_option("--report", acoustics_args->report_path, "Also write the JSON report to this file");
  a->callback([acoustics_args] { runAcoustics(*acoustics_args); });

  auto vox_args = std::make_shared<VoxelizeArgs>();
  CLI::App* v = app.add_subcommand(
      "voxelize", "Build a map from a triangle mesh whose faces carry material names");
  v->add_option("mesh", vox_args->mesh_path,
                "Mesh (.obj with usemtl, .ply with a face material/category property)")
      ->required();
  v->add_option("-o,--output", vox_args->output, "Map file to write (.smap)")->required();
  v->add_option("--resolution", vox_args->resolution_m, "Voxel size, m (default 0.05)");
  v->add_option("--scale", vox_args->scale_m_per_unit,
                "Metres per mesh unit, e.g. 0.001 for a mesh in millimetres (default 1)");
  addMaterialOptions(*v, vox_args->materials);
  v->add_option(
      "--default-material", vox_args->default_material,
      "Material (or category) for faces whose material is unknown; without it they are an error");
  v->add_option("--seed", vox_args->seed,
                "A point inside the room (x y z, m); default: the largest enclosed space")
      ->expected(3);
  v->add_flag("--outside-free", vox_args->outside_free,
              "Also mark the outside free (single objects)");
  v->add_flag("--no-fill", vox_args->no_fill, "Do not mark the enclosed interior free");
  v->callback([vox_args] { runVoxelize(*vox_args); });
}

void registerAcousticsBench(CLI::App& bench) {
  auto res = std::make_shared<double>(0.02);
  auto repeat = std::make_shared<int>(3);
  CLI::App* b = bench.add_subcommand(
      "acoustics", "Acoustic analysis of a furnished room (target: < 1 s at 2 cm)");
  b->add_option("--resolution", *res, "Voxel size, m (default 0.02)");
  b->add_option("--repeat", *repeat, "Runs; the best is reported (default 3)");
  b->callback([res, repeat] {
    if (!(*res >= 0.005 && *res <= 0.5))
      fail(makeError("--resolution {} must be in [0.005, 0.5] m", *res));
    runBench(*res, std::max(1, *repeat));
  });
}

}  // namespace sonomap::app
