#pragma once
// Geometric room acoustics on a map: for every source, image sources up to an order for the
// early specular part and stochastic ray tracing for the rest (hybrid), recorded at every
// receiver; per pair the energy-time histogram per band, its Schroeder decay and ISO 3382-1
// parameters, the early reflections, and a broadband impulse response. docs/simulation.md.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "sonomap/acoustics/air_absorption.hpp"
#include "sonomap/simulation/acoustic_scene.hpp"
#include "sonomap/simulation/image_sources.hpp"
#include "sonomap/simulation/impulse_response.hpp"
#include "sonomap/simulation/ray_tracing.hpp"
#include "sonomap/simulation/room_parameters.hpp"

namespace sonomap::simulation {

struct SimulationOptions {
  int max_order = 3;       ///< image-source order (0: direct sound only)
  RayTracingOptions rays;  ///< speed of sound, air and skip order are set by simulate()
  acoustics::AtmosphereOptions atmosphere;
  bool air_absorption = true;
  double speed_of_sound_m_s = 0.0;  ///< <= 0: from the temperature (speedOfSound_m_s)
  bool impulse_responses = true;
  int sample_rate_hz = 48000;

  [[nodiscard]] Status validate() const;
};

struct PairResult {
  std::size_t source = 0, receiver = 0;
  double distance_m = 0.0;      ///< straight line
  bool direct_visible = false;  ///< the direct sound is not blocked
  double t0_s = 0.0;            ///< first arrival (time 0 of the parameters)
  std::vector<SpecularPath> early;
  EnergyHistogram late;   ///< ray-traced part (without the paths image sources give)
  EnergyHistogram total;  ///< early + late
  std::array<BandParameters, kNumAnalysisBands> parameters{};
  std::vector<float> impulse_response;  ///< at sample_rate_hz; empty if not asked for
};

struct SimulationResult {
  std::vector<Eigen::Vector3d> sources, receivers;
  double speed_of_sound_m_s = 0.0;
  BandValues air_attenuation_per_m{};
  std::vector<RayTracingStats> ray_tracing;  ///< per source
  std::vector<PairResult> pairs;             ///< source-major
  double image_source_seconds = 0.0;
  double total_seconds = 0.0;
};

/// Simulates every source with every receiver. Errors: a position outside the map or inside an
/// occupied voxel (named by its index), bad options.
[[nodiscard]] Expected<SimulationResult> simulate(const AcousticScene& scene,
                                                  const std::vector<Eigen::Vector3d>& sources,
                                                  const std::vector<Eigen::Vector3d>& receivers,
                                                  const SimulationOptions& options);

/// The result as one JSON object; with curves, each pair also carries its energy histogram and
/// Schroeder curves (large). `wav_files` (optional, per pair) name the impulse responses written.
[[nodiscard]] std::string simulationToJson(const SimulationResult& result,
                                           const AcousticScene& scene,
                                           const SimulationOptions& options, bool curves,
                                           const std::vector<std::string>& wav_files = {});

}  // namespace sonomap::simulation
