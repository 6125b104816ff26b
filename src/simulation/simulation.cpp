#include "sonomap/simulation/simulation.hpp"

#include <chrono>
#include <cmath>

#include <nlohmann/json.hpp>

namespace sonomap::simulation {
namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

Status checkPosition(const AcousticScene& scene, const Eigen::Vector3d& p, const char* what,
                     std::size_t index) {
  std::size_t cell = 0;
  if (!p.allFinite()) return makeError("{} {}: position is not finite", what, index);
  if (!scene.cellOfPoint(p, cell) || scene.grid().onShell(cell)) {
    return makeError("{} {} ({}, {}, {}) is outside the map", what, index, p.x(), p.y(), p.z());
  }
  if (scene.grid().occupied(cell)) {
    return makeError("{} {} ({}, {}, {}) is inside an occupied voxel", what, index, p.x(), p.y(),
                     p.z());
  }
  return {};
}

nlohmann::json vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

}  // namespace

Status SimulationOptions::validate() const {
  if (max_order < 0 || max_order > 8)
    return makeError("image-source order {} must be in [0, 8]", max_order);
  if (rays.rays > 100'000'000) return makeError("{} rays is more than 10^8", rays.rays);
  if (!(sample_rate_hz >= 8000 && sample_rate_hz <= 192000))
    return makeError("sample rate {} Hz must be in [8000, 192000]", sample_rate_hz);
  if (air_absorption) return atmosphere.validate();
  return {};
}

Expected<SimulationResult> simulate(const AcousticScene& scene,
                                    const std::vector<Eigen::Vector3d>& sources,
                                    const std::vector<Eigen::Vector3d>& receivers,
                                    const SimulationOptions& options) {
  const auto start = Clock::now();
  if (Status s = options.validate(); !s) return s.error();
  if (sources.empty() || receivers.empty())
    return makeError("give at least one source and one receiver");
  for (std::size_t i = 0; i < sources.size(); ++i)
    if (Status s = checkPosition(scene, sources[i], "source", i); !s) return s.error();
  for (std::size_t i = 0; i < receivers.size(); ++i)
    if (Status s = checkPosition(scene, receivers[i], "receiver", i); !s) return s.error();

  SimulationResult result;
  result.sources = sources;
  result.receivers = receivers;
  result.speed_of_sound_m_s = options.speed_of_sound_m_s > 0
                                  ? options.speed_of_sound_m_s
                                  : acoustics::speedOfSound_m_s(options.atmosphere.temperature_c);
  result.air_attenuation_per_m =
      options.air_absorption ? acoustics::airEnergyAttenuationBands_per_m(options.atmosphere)
                             : BandValues{};
  RayTracingOptions ray_options = options.rays;
  ray_options.speed_of_sound_m_s = result.speed_of_sound_m_s;
  ray_options.air_attenuation_per_m = result.air_attenuation_per_m;
  ray_options.skip_specular_order = options.max_order;
  ImageSourceOptions is_options;
  is_options.max_order = options.max_order;
  is_options.speed_of_sound_m_s = result.speed_of_sound_m_s;
  is_options.air_attenuation_per_m = result.air_attenuation_per_m;

  for (std::size_t s = 0; s < sources.size(); ++s) {
    ray_options.seed = options.rays.seed + 0x51ED2701ull * s;  // independent, reproducible
    auto traced = traceRays(scene, sources[s], receivers, ray_options);
    if (!traced) return traced.error();
    result.ray_tracing.push_back(traced->stats);
    for (std::size_t r = 0; r < receivers.size(); ++r) {
      PairResult pair;
      pair.source = s;
      pair.receiver = r;
      pair.distance_m = (sources[s] - receivers[r]).norm();
      const auto t_is = Clock::now();
      pair.early = findSpecularPaths(scene, sources[s], receivers[r], is_options);
      result.image_source_seconds += secondsSince(t_is);
      pair.direct_visible = !pair.early.empty() && pair.early.front().order == 0;
      pair.late = std::move(traced->receivers[r]);
      pair.total = pair.late;
      for (const SpecularPath& p : pair.early) pair.total.add(p.delay_s, p.energy);
      // Time 0: the direct sound, else the first arrival of any energy.
      pair.t0_s = pair.distance_m / result.speed_of_sound_m_s;
      if (!pair.direct_visible) {
        double first = pair.early.empty() ? INFINITY : pair.early.front().delay_s;
        for (std::size_t j = 0; j < pair.total.bins && !(j * pair.total.bin_s > first); ++j) {
          bool any = false;
          for (int b = 0; b < kNumAnalysisBands; ++b) any = any || pair.total.at(j, b) > 0;
          if (any) {
            first = std::min(first, static_cast<double>(j) * pair.total.bin_s);
            break;
          }
        }
        if (std::isfinite(first)) pair.t0_s = first;
      }
      for (int b = 0; b < kNumAnalysisBands; ++b)
        pair.parameters[b] = roomParameters(pair.total, b, pair.t0_s);
      if (options.impulse_responses) {
        ImpulseResponseOptions ir;
        ir.sample_rate_hz = options.sample_rate_hz;
        ir.seed = options.rays.seed ^ (0x9E37ull * (s * receivers.size() + r + 1));
        pair.impulse_response = synthesizeImpulseResponse(pair.early, pair.late, ir);
      }
      result.pairs.push_back(std::move(pair));
    }
  }
  result.total_seconds = secondsSince(start);
  return result;
}

std::string simulationToJson(const SimulationResult& result, const AcousticScene& scene,
                             const SimulationOptions& options, bool curves,
                             const std::vector<std::string>& wav_files) {
  using nlohmann::json;
  json j;
  j["bands_hz"] = acoustics::kAnalysisBands_hz;
  j["speed_of_sound_m_s"] = result.speed_of_sound_m_s;
  j["air_attenuation_per_m"] = result.air_attenuation_per_m;
  j["settings"] = {{"rays", options.rays.rays},
                   {"max_order", options.max_order},
                   {"duration_s", options.rays.duration_s},
                   {"bin_s", options.rays.bin_s},
                   {"receiver_radius_m", options.rays.receiver_radius_m},
                   {"seed", options.rays.seed}};
  json materials = json::array();
  for (const SceneMaterial& m : scene.materials())
    materials.push_back(
        {{"name", m.name}, {"absorption", m.absorption}, {"scattering", m.scattering}});
  j["scene"] = {
      {"resolution_m", scene.resolution_m()},
      {"planes", scene.planes().size()},
      {"volume_m3", scene.volume().volume_m3},
      {"volume_method",
       scene.volume().method == acoustics::VolumeMethod::kEnclosed ? "enclosed" : "observed_free"},
      {"surface_area_m2", scene.surfaceArea_m2()},
      {"closure", scene.closure()},
      {"inferred_cells", scene.inferredCells()},
      {"materials", materials}};
  j["sources"] = json::array();
  for (const auto& s : result.sources) j["sources"].push_back(vec(s));
  j["receivers"] = json::array();
  for (const auto& r : result.receivers) j["receivers"].push_back(vec(r));
  j["ray_tracing"] = json::array();
  for (std::size_t s = 0; s < result.ray_tracing.size(); ++s) {
    const RayTracingStats& st = result.ray_tracing[s];
    j["ray_tracing"].push_back(
        {{"source", s},
         {"rays", st.rays},
         {"reflections", st.reflections},
         {"escaped_rays", st.escaped_rays},
         {"escaped_energy", st.escaped_energy},
         {"mean_free_path_m", st.mean_free_path_m},
         {"seconds", st.seconds},
         {"reflections_per_s",
          st.seconds > 0 ? static_cast<double>(st.reflections) / st.seconds : 0.0}});
  }
  j["pairs"] = json::array();
  for (std::size_t i = 0; i < result.pairs.size(); ++i) {
    const PairResult& p = result.pairs[i];
    json params;
    const auto band = [&](auto member) {
      json a = json::array();
      for (const auto& bp : p.parameters) a.push_back(number(bp.*member));
      return a;
    };
    params["edt_s"] = band(&BandParameters::edt_s);
    params["t20_s"] = band(&BandParameters::t20_s);
    params["t30_s"] = band(&BandParameters::t30_s);
    params["c50_db"] = band(&BandParameters::c50_db);
    params["c80_db"] = band(&BandParameters::c80_db);
    params["d50"] = band(&BandParameters::d50);
    params["ts_s"] = band(&BandParameters::ts_s);
    json early = json::array();
    for (const SpecularPath& path : p.early) {
      json gains = json::array(), mats = json::array(), points = json::array();
      for (const double e : path.energy) gains.push_back(number(10.0 * std::log10(4.0 * M_PI * e)));
      for (const std::uint16_t m : path.materials) mats.push_back(scene.materials()[m].name);
      for (const auto& x : path.points) points.push_back(vec(x));
      early.push_back({{"order", path.order},
                       {"delay_s", path.delay_s},
                       {"distance_m", path.distance_m},
                       {"arrival_direction", vec(path.arrival_direction)},
                       {"image_source", vec(path.image_source)},
                       {"planes", path.planes},
                       {"materials", mats},
                       {"points", points},
                       {"gain_db", gains}});
    }
    json pj = {{"source", p.source},
               {"receiver", p.receiver},
               {"distance_m", p.distance_m},
               {"direct_visible", p.direct_visible},
               {"t0_s", p.t0_s},
               {"parameters", params},
               {"early_reflections", early}};
    if (i < wav_files.size() && !wav_files[i].empty()) pj["impulse_response"] = wav_files[i];
    if (curves) {
      json hist = json::array(), schroeder = json::array();
      for (std::size_t b = 0; b < p.total.bins; ++b) {
        json row = json::array();
        for (int k = 0; k < kNumAnalysisBands; ++k) row.push_back(p.total.at(b, k));
        hist.push_back(row);
      }
      for (int k = 0; k < kNumAnalysisBands; ++k) {
        json curve = json::array();
        for (const double d : schroederDecay_dB(p.total, k, p.t0_s)) curve.push_back(number(d));
        schroeder.push_back(curve);
      }
      pj["energy_histogram"] = {{"bin_s", p.total.bin_s}, {"energy", hist}};
      pj["schroeder_db"] = schroeder;
    }
    j["pairs"].push_back(pj);
  }
  j["seconds"] = {{"total", result.total_seconds}, {"image_sources", result.image_source_seconds}};
  return j.dump(-1);
}

}  // namespace sonomap::simulation
