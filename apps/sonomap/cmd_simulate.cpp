// `sonomap simulate`: geometric room acoustics on a map (or a mesh voxelized on the fly):
// image sources + ray tracing, ISO 3382-1 parameters per band, impulse responses as WAV, early
// reflections as JSON. `sonomap bench simulate`: its speed on the demo-sized furnished room.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <thread>

#include <nlohmann/json.hpp>

#include "bench_scenes.hpp"
#include "command.hpp"
#include "material_options.hpp"
#include "sonomap/acoustics/room_acoustics.hpp"
#include "sonomap/core/atomic_file.hpp"
#include "sonomap/export/mesh_io.hpp"
#include "sonomap/export/mesh_voxelize.hpp"
#include "sonomap/map/map_file.hpp"
#include "sonomap/simulation/reflection_path.hpp"
#include "sonomap/simulation/simulation.hpp"

namespace sonomap::app {
namespace {

// What the scene is made of: the input and its materials (simulate and trace alike).
struct SceneArgs {
  std::string input;
  MaterialArgs materials;
  std::string unknown_material;
  double scattering = 0.1;
  double resolution_m = 0.05;  // meshes
  double scale_m_per_unit = 1.0;
  bool no_envelope = false;
  bool no_object_completion = false;
};

// The air the sound travels through (ISO 9613-1 absorption).
struct AirArgs {
  double temperature_c = 20.0;
  double humidity_percent = 50.0;
  double pressure_kpa = 101.325;
  bool no_air = false;

  [[nodiscard]] acoustics::AtmosphereOptions atmosphere() const {
    return {temperature_c, humidity_percent, pressure_kpa};
  }
};

void addAirOptions(CLI::App& s, AirArgs& a) {
  s.add_option("--temperature", a.temperature_c, "Air temperature, C (default 20)");
  s.add_option("--humidity", a.humidity_percent, "Relative humidity, % (default 50)");
  s.add_option("--pressure", a.pressure_kpa, "Air pressure, kPa (default 101.325)");
  s.add_flag("--no-air", a.no_air, "Leave out air absorption");
}

struct SimulateArgs {
  SceneArgs scene;
  AirArgs air;
  std::vector<std::string> sources, receivers;
  std::string output_dir;
  bool json = false;
  std::size_t rays = 100'000;
  int order = 3;
  double duration_s = 2.0;
  double bin_ms = 1.0;
  double receiver_radius_m = 0.3;
  std::uint64_t seed = 1;
  int threads = 0;
};

struct TraceArgs {
  SceneArgs scene;
  std::string from;
  std::string direction;
  int bounces = 3;
  double max_distance_m = 100.0;
  bool json = false;
  AirArgs air;
};

struct LoadedScene {
  map::VoxelMap map;
  acoustics::MaterialDatabase db;
  acoustics::MaterialAssignment assignment;
  simulation::AcousticScene scene;
};

bool isMesh(const std::filesystem::path& p) {
  const std::string ext = p.extension().string();
  return ext == ".obj" || ext == ".ply" || ext == ".OBJ" || ext == ".PLY";
}

/// Reads the map (or voxelizes the mesh) and builds its acoustic scene; fails the command with a
/// message naming the file.
LoadedScene loadScene(const SceneArgs& args) {
  if (!(args.scattering >= 0 && args.scattering <= 1))
    fail(makeError("--scattering {} must be in [0, 1]", args.scattering));
  orFail(checkRegularFileForReading(args.input));
  auto [db, assignment] = loadMaterials(args.materials);
  map::VoxelMap m = [&] {
    if (!isMesh(args.input)) return orFail(map::loadMap(args.input));
    const auto mesh = orFail(exporting::readMesh(args.input));
    exporting::VoxelizeOptions vo;
    vo.resolution_m = args.resolution_m;
    vo.scale_m_per_unit = args.scale_m_per_unit;
    return orFail(exporting::voxelizeMesh(mesh, assignment, vo)).map;
  }();
  checkAssignmentCovers(args.materials, db, assignment, mapCategories(m), args.input);
  simulation::SceneOptions so;
  so.default_scattering = args.scattering;
  so.unknown_material = args.unknown_material;
  so.envelope.enabled = !args.no_envelope;
  so.envelope.complete_objects = !args.no_object_completion;
  auto scene = orFail(simulation::AcousticScene::build(m, db, assignment, so));
  return {std::move(m), std::move(db), std::move(assignment), std::move(scene)};
}

void addSceneOptions(CLI::App& s, SceneArgs& a) {
  s.add_option("input", a.input, "Map (.smap) or mesh (.obj, .ply: voxelized at --resolution)")
      ->required();
  addMaterialOptions(s, a.materials);
  s.add_option("--unknown-material", a.unknown_material,
               "Material of surfaces without a category (default: the mean of the known ones)");
  s.add_option("--scattering", a.scattering,
               "Scattering of materials without scattering data (default 0.1)");
  s.add_option("--resolution", a.resolution_m, "Voxel size for a mesh input, m (default 0.05)");
  s.add_option("--scale", a.scale_m_per_unit,
               "Metres per mesh unit for a mesh input (0.001 for millimetres; default 1)");
  s.add_flag("--no-envelope", a.no_envelope,
             "Do not close an open scan with its room envelope (sound leaves through its holes)");
  s.add_flag("--no-object-completion", a.no_object_completion,
             "With the envelope, leave the furniture as seen (hidden parts of seats and table "
             "tops stay air)");
}

/// "x,y,z" in metres.
Expected<Eigen::Vector3d> parsePosition(const std::string& text, const char* option) {
  Eigen::Vector3d p;
  const char* s = text.c_str();
  for (int i = 0; i < 3; ++i) {
    char* end = nullptr;
    p[i] = std::strtod(s, &end);
    const char want = i < 2 ? ',' : '\0';
    if (end == s || *end != want || !std::isfinite(p[i]))
      return makeError("{} '{}': expected x,y,z in metres (e.g. 1.5,2,1.2)", option, text);
    s = end + (i < 2 ? 1 : 0);
  }
  return p;
}

simulation::SimulationOptions simulationOptions(const SimulateArgs& a) {
  simulation::SimulationOptions o;
  o.max_order = a.order;
  o.rays.rays = a.rays;
  o.rays.duration_s = a.duration_s;
  o.rays.bin_s = a.bin_ms / 1000.0;
  o.rays.receiver_radius_m = a.receiver_radius_m;
  o.rays.seed = a.seed;
  o.rays.threads = a.threads;
  o.atmosphere = a.air.atmosphere();
  o.air_absorption = !a.air.no_air;
  return o;
}

std::string formatValue(double v, const char* format) {
  if (!std::isfinite(v)) return "-";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, format, v);
  return buffer;
}

void printText(const simulation::SimulationResult& r, const simulation::AcousticScene& scene,
               const acoustics::RoomAcousticsReport& reference) {
  std::printf("scene: %.3f m voxels, %zu planes, volume %.1f m3, surface %.1f m2, %s",
              scene.resolution_m(), scene.planes().size(), scene.volume().volume_m3,
              scene.surfaceArea_m2(), scene.closure().c_str());
  if (scene.inferredCells() > 0) std::printf(" (%zu voxels inferred)", scene.inferredCells());
  std::printf("\n");
  for (std::size_t s = 0; s < r.ray_tracing.size(); ++s) {
    const auto& st = r.ray_tracing[s];
    std::printf(
        "source %zu: %zu rays, %zu reflections in %.2f s (%.1f M reflections/s), mean free path "
        "%.2f m, %.1f %% of the energy escaped through holes\n",
        s, st.rays, st.reflections, st.seconds,
        st.seconds > 0 ? static_cast<double>(st.reflections) / st.seconds / 1e6 : 0.0,
        st.mean_free_path_m, 100.0 * st.escaped_energy[2]);
  }
  for (const auto& p : r.pairs) {
    std::printf("\nsource %zu -> receiver %zu: %.2f m, direct sound %s, %zu specular paths\n",
                p.source, p.receiver, p.distance_m, p.direct_visible ? "visible" : "blocked",
                p.early.size());
    std::printf("%-7s %7s %7s %7s %8s %8s %6s %7s %11s\n", "band Hz", "EDT s", "T20 s", "T30 s",
                "C50 dB", "C80 dB", "D50", "Ts ms", "Eyring s");
    for (int b = 0; b < simulation::kNumAnalysisBands; ++b) {
      const auto& q = p.parameters[b];
      std::printf("%-7.0f %7s %7s %7s %8s %8s %6s %7s %11s\n", acoustics::kAnalysisBands_hz[b],
                  formatValue(q.edt_s, "%.2f").c_str(), formatValue(q.t20_s, "%.2f").c_str(),
                  formatValue(q.t30_s, "%.2f").c_str(), formatValue(q.c50_db, "%.1f").c_str(),
                  formatValue(q.c80_db, "%.1f").c_str(), formatValue(q.d50, "%.2f").c_str(),
                  formatValue(1000.0 * q.ts_s, "%.0f").c_str(),
                  formatValue(reference.reverberation.rt60_eyring_s[b], "%.2f").c_str());
    }
  }
}

void runSimulate(const SimulateArgs& args) {
  std::vector<PathArgument> inputs = materialInputs(args.scene.materials);
  inputs.push_back({"<input>", args.scene.input});
  orFail(checkOutputsSpareInputs(inputs, {{"-o", args.output_dir}}));
  if (!(args.bin_ms > 0 && args.bin_ms <= 100))
    fail(makeError("--bin-ms {} must be in (0, 100]", args.bin_ms));
  if (args.threads < 0) fail(makeError("--threads {} must be >= 0 (0: all cores)", args.threads));
  if (args.rays == 0) fail(makeError("--rays must be positive"));
  std::vector<Eigen::Vector3d> sources, receivers;
  for (const auto& s : args.sources) sources.push_back(orFail(parsePosition(s, "--source")));
  for (const auto& r : args.receivers) receivers.push_back(orFail(parsePosition(r, "--receiver")));
  const auto options = simulationOptions(args);
  orFail(options.validate());

  const LoadedScene loaded = loadScene(args.scene);
  const auto& scene = loaded.scene;
  acoustics::RoomAcousticsOptions ro;
  ro.unknown_material = args.scene.unknown_material;
  ro.envelope.enabled = !args.scene.no_envelope;
  ro.envelope.complete_objects = !args.scene.no_object_completion;
  ro.reverberation.atmosphere = options.atmosphere;
  ro.reverberation.air_absorption = options.air_absorption;
  const auto reference =
      orFail(acoustics::analyzeRoom(loaded.map, loaded.db, loaded.assignment, ro));

  auto result = orFail(simulation::simulate(scene, sources, receivers, options));
  const auto wrapError = [&](const Status& s) {
    if (!s) fail(makeError("{} (input {})", s.error().message, args.scene.input));
  };
  std::vector<std::string> wavs;
  if (!args.output_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(args.output_dir, ec);
    if (ec)
      fail(makeError("{}: cannot create the output folder: {}", args.output_dir, ec.message()));
    for (const auto& p : result.pairs) {
      const std::string name =
          "rir_s" + std::to_string(p.source) + "_r" + std::to_string(p.receiver) + ".wav";
      wrapError(simulation::writeWav(std::filesystem::path(args.output_dir) / name,
                                     p.impulse_response, options.sample_rate_hz));
      wavs.push_back(name);
    }
    const std::string report = simulation::simulationToJson(result, scene, options, true, wavs);
    wrapError(writeFileAtomically(std::filesystem::path(args.output_dir) / "simulation.json",
                                  [&](std::ostream& out) -> Status {
                                    out << report << '\n';
                                    return {};
                                  }));
  }
  if (args.json) {
    auto j =
        nlohmann::json::parse(simulation::simulationToJson(result, scene, options, false, wavs));
    j["reference"] = {{"rt60_sabine_s", reference.reverberation.rt60_sabine_s},
                      {"rt60_eyring_s", reference.reverberation.rt60_eyring_s}};
    std::printf("%s\n", j.dump().c_str());
  } else {
    printText(result, scene, reference);
    if (!args.output_dir.empty())
      std::printf("\nwrote %s/simulation.json and %zu impulse responses (48 kHz float WAV)\n",
                  args.output_dir.c_str(), wavs.size());
  }
}

/// "az,el" in degrees.
Expected<std::pair<double, double>> parseAzimuthElevation(const std::string& text) {
  double v[2];
  const char* s = text.c_str();
  for (int i = 0; i < 2; ++i) {
    char* end = nullptr;
    v[i] = std::strtod(s, &end);
    const char want = i == 0 ? ',' : '\0';
    if (end == s || *end != want || !std::isfinite(v[i]))
      return makeError("--direction '{}': expected az,el in degrees (e.g. 30,-10)", text);
    s = end + 1;
  }
  if (v[1] < -90 || v[1] > 90)
    return makeError("--direction '{}': elevation {} must be in [-90, 90] degrees", text, v[1]);
  return std::make_pair(v[0], v[1]);
}

void runTrace(const TraceArgs& args) {
  const Eigen::Vector3d from = orFail(parsePosition(args.from, "--from"));
  const auto [az, el] = orFail(parseAzimuthElevation(args.direction));
  simulation::ReflectionPathOptions o;
  o.max_bounces = args.bounces;
  o.max_distance_m = args.max_distance_m;
  const acoustics::AtmosphereOptions atmosphere = args.air.atmosphere();
  if (!args.air.no_air) {
    orFail(atmosphere.validate());
    o.air_attenuation_per_m = acoustics::airEnergyAttenuationBands_per_m(atmosphere);
  }
  const LoadedScene loaded = loadScene(args.scene);
  const auto path = orFail(simulation::traceReflectionPath(
      loaded.scene, from, simulation::directionFromAzimuthElevation(az, el), o));
  const auto& materials = loaded.scene.materials();
  if (args.json) {
    nlohmann::json segments = nlohmann::json::array();
    for (const auto& seg : path) {
      nlohmann::json j = {{"start", {seg.start_W.x(), seg.start_W.y(), seg.start_W.z()}},
                          {"end", {seg.end_W.x(), seg.end_W.y(), seg.end_W.z()}},
                          {"length_m", seg.length_m},
                          {"distance_m", seg.distance_m},
                          {"reflects", seg.reflects},
                          {"escaped", seg.escaped},
                          {"energy", seg.energy}};
      if (seg.reflects) {
        j["material"] = materials[seg.material].name;
        j["plane"] = seg.plane;
        j["normal"] = {seg.normal.x(), seg.normal.y(), seg.normal.z()};
      }
      segments.push_back(j);
    }
    const nlohmann::json out = {{"from", {from.x(), from.y(), from.z()}},
                                {"azimuth_deg", az},
                                {"elevation_deg", el},
                                {"bands_hz", acoustics::kAnalysisBands_hz},
                                {"segments", segments}};
    std::printf("%s\n", out.dump().c_str());
    return;
  }
  std::printf("from (%.3f, %.3f, %.3f) toward azimuth %.1f, elevation %.1f deg:\n", from.x(),
              from.y(), from.z(), az, el);
  std::printf("%-3s %-26s %-26s %8s %8s  %-18s %s\n", "#", "start m", "end m", "length", "total",
              "surface", "energy left 125 Hz..4 kHz");
  for (std::size_t i = 0; i < path.size(); ++i) {
    const auto& seg = path[i];
    const std::string end = seg.reflects ? materials[seg.material].name
                                         : (seg.escaped ? "left the map" : "max distance");
    std::string energy;
    for (const double e : seg.energy) energy += fmt::format(" {:.3f}", e);
    std::printf("%-3zu (%6.3f, %6.3f, %6.3f)   (%6.3f, %6.3f, %6.3f)   %8.3f %8.3f  %-18s%s\n", i,
                seg.start_W.x(), seg.start_W.y(), seg.start_W.z(), seg.end_W.x(), seg.end_W.y(),
                seg.end_W.z(), seg.length_m, seg.distance_m, end.c_str(), energy.c_str());
  }
}

void runBench(std::size_t rays, int order, double duration_s) {
  using Clock = std::chrono::steady_clock;
  const map::VoxelMap m = furnishedRoom(0.05);
  const auto db = orFail(acoustics::MaterialDatabase::loadDefault());
  const auto assignment = acoustics::MaterialAssignment::paperDefault();
  const auto t0 = Clock::now();
  const auto scene = orFail(simulation::AcousticScene::build(m, db, assignment));
  const double scene_s = std::chrono::duration<double>(Clock::now() - t0).count();
  simulation::SimulationOptions o;
  o.max_order = order;
  o.rays.rays = rays;
  o.rays.duration_s = duration_s;
  o.impulse_responses = true;
  const Eigen::Vector3d source(1.0, 1.5, 1.2), receiver(5.0, 4.5, 1.2);
  const auto timed = [&](int threads) {
    o.rays.threads = threads;
    const auto a = Clock::now();
    auto r = orFail(simulation::simulate(scene, {source}, {receiver}, o));
    return std::make_pair(std::chrono::duration<double>(Clock::now() - a).count(), std::move(r));
  };
  const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const auto [one_s, one] = timed(1);
  const auto [all_s, all] = timed(cores);
  const auto& st = all.ray_tracing[0];
  const double per_s = static_cast<double>(st.reflections) / st.seconds;
  std::printf("machine: %s, %d cores\n", cpuModelName().c_str(), cores);
  std::printf("scene: furnished 6.7 x 6.8 x 2.5 m room at 5 cm, %zu planes, built in %.2f s\n",
              scene.planes().size(), scene_s);
  std::printf(
      "simulate: %zu rays, %.1f s decay, image sources to order %d: %.2f s on %d cores (1 core: "
      "%.2f s, %.2fx); ray tracing %.2f s, image sources %.3f s, %zu specular paths\n",
      rays, duration_s, order, all_s, cores, one_s, one_s / all_s, st.seconds,
      all.image_source_seconds, all.pairs[0].early.size());
  std::printf("%zu reflections: %.1f M rays x reflections per second\n", st.reflections,
              per_s / 1e6);
  nlohmann::json j = {{"benchmark", "simulate"},
                      {"rays", rays},
                      {"max_order", order},
                      {"duration_s", duration_s},
                      {"planes", scene.planes().size()},
                      {"seconds", all_s},
                      {"seconds_1_thread", one_s},
                      {"thread_speedup", one_s / all_s},
                      {"ray_tracing_s", st.seconds},
                      {"image_sources_s", all.image_source_seconds},
                      {"reflections", st.reflections},
                      {"reflections_per_s", per_s},
                      {"target_s", 10.0},
                      {"within_target", all_s <= 10.0},
                      {"t30_500hz_s", all.pairs[0].parameters[2].t30_s}};
  std::printf("%s\n", j.dump().c_str());
}

}  // namespace

void registerSimulateCommand(CLI::App& app) {
  auto a = std::make_shared<SimulateArgs>();
  CLI::App* s = app.add_subcommand(
      "simulate",
      "Room acoustics by simulation: image sources + ray tracing on a map or mesh; ISO 3382 "
      "parameters, impulse responses, early reflections");
  addSceneOptions(*s, a->scene);
  s->add_option("--source", a->sources, "Source position x,y,z in metres (repeat for more)")
      ->required();
  s->add_option("--receiver", a->receivers, "Receiver position x,y,z in metres (repeat)")
      ->required();
  s->add_option("-o,--output", a->output_dir,
                "Folder for simulation.json (all curves, early reflections) and rir_s<i>_r<j>.wav");
  s->add_flag("--json", a->json, "Print one JSON object (parameters and early reflections)");
  s->add_option("--rays", a->rays, "Rays per source (default 100000)");
  s->add_option("--order", a->order, "Image-source order (default 3)");
  s->add_option("--duration", a->duration_s, "Length of the response, s (default 2)");
  s->add_option("--bin-ms", a->bin_ms, "Energy histogram bin, ms (default 1)");
  s->add_option("--receiver-radius", a->receiver_radius_m,
                "Radius of the ray tracer's receiver spheres, m (default 0.3)");
  s->add_option("--seed", a->seed, "Random seed (the result is the same for the same seed)");
  s->add_option("--threads", a->threads, "Threads (default 0: all cores)");
  addAirOptions(*s, a->air);
  s->callback([a] { runSimulate(*a); });
}

void registerTraceCommand(CLI::App& app) {
  auto a = std::make_shared<TraceArgs>();
  CLI::App* t = app.add_subcommand(
      "trace",
      "Follow an acoustic ray from a microphone along a direction of arrival, reflecting "
      "specularly: each segment with its surface, material and the energy left per band");
  addSceneOptions(*t, a->scene);
  t->add_option("--from", a->from, "Start (the microphone) x,y,z in metres")->required();
  t->add_option("--direction", a->direction,
                "Direction az,el in degrees (azimuth from +x toward +y, elevation up)")
      ->required();
  t->add_option("--bounces", a->bounces, "Reflections to follow (default 3)")
      ->check(CLI::Range(0, 1000));
  t->add_option("--max-distance", a->max_distance_m, "Path length limit, m (default 100)");
  t->add_flag("--json", a->json, "Print one JSON object");
  addAirOptions(*t, a->air);
  t->callback([a] { runTrace(*a); });
}

void registerSimulateBench(CLI::App& bench) {
  auto rays = std::make_shared<std::size_t>(100'000);
  auto order = std::make_shared<int>(3);
  auto duration = std::make_shared<double>(2.0);
  CLI::App* b = bench.add_subcommand(
      "simulate", "Simulation of the demo-sized furnished room at 5 cm (target: <= 10 s)");
  b->add_option("--rays", *rays, "Rays (default 100000)");
  b->add_option("--order", *order, "Image-source order (default 3)");
  b->add_option("--duration", *duration, "Decay length, s (default 2)");
  b->callback([rays, order, duration] { runBench(*rays, *order, *duration); });
}

}  // namespace sonomap::app
