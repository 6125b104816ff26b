#pragma once
// The late, diffuse part of a room response: stochastic ray tracing (Krokstad et al. 1968;
// Vorlaender 2008, ch. 11) through the scene's voxel grid. Each ray carries energy per band; a
// reflection multiplies it by (1 - absorption) and sends the ray on specularly or, with the
// surface's scattering probability, in a Lambert (cosine) direction. Receivers are spheres:
// a ray crossing one adds energy * chord / sphere volume to the arrival time's bin, so that a
// free-field source of unit power gives 1 / (4 pi d^2), as the image sources do.
//
// With skip_specular_order = K, segments a ray reaches by K or fewer purely specular
// reflections are not counted: the image sources give those exactly (the hybrid method).

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "sonomap/simulation/acoustic_scene.hpp"

namespace sonomap::simulation {

struct RayTracingOptions {
  std::size_t rays = 100'000;
  double duration_s = 2.0;
  double bin_s = 0.001;
  double receiver_radius_m = 0.3;
  int skip_specular_order = -1;  ///< -1: count every path (ray tracing alone)
  double speed_of_sound_m_s = 343.0;
  BandValues air_attenuation_per_m{};
  std::uint64_t seed = 1;
  int threads = 0;  ///< 0: the hardware's
  /// Rays per deterministic work unit (results do not depend on the thread count).
  std::size_t rays_per_chunk = 4096;
  int max_reflections = 100'000;
};

/// Energy-time histogram of one receiver: energy(bin, band) at bins * kNumAnalysisBands.
struct EnergyHistogram {
  double bin_s = 0.001;
  std::size_t bins = 0;
  std::vector<double> energy;  ///< [bin * kNumAnalysisBands + band]

  [[nodiscard]] double& at(std::size_t bin, int band) {
    return energy[bin * kNumAnalysisBands + static_cast<std::size_t>(band)];
  }
  [[nodiscard]] double at(std::size_t bin, int band) const {
    return energy[bin * kNumAnalysisBands + static_cast<std::size_t>(band)];
  }
  void resize(std::size_t n_bins, double bin_width_s) {
    bins = n_bins;
    bin_s = bin_width_s;
    energy.assign(n_bins * kNumAnalysisBands, 0.0);
  }
  /// Adds `e` per band at time t_s (ignored past the end).
  void add(double t_s, const BandValues& e);
};

struct RayTracingStats {
  std::size_t rays = 0;
  std::size_t reflections = 0;
  std::size_t escaped_rays = 0;   ///< rays that left the map's bounds (holes in the scan)
  BandValues escaped_energy{};    ///< fraction of the emitted energy that left
  double mean_free_path_m = 0.0;  ///< between reflections
  double seconds = 0.0;
};

struct RayTracingResult {
  std::vector<EnergyHistogram> receivers;
  RayTracingStats stats;
};

/// Traces options.rays rays from source_W (in an air cell of the scene) and records them at
/// every receiver. Errors: a source outside the map or in an occupied voxel, bad options.
[[nodiscard]] Expected<RayTracingResult> traceRays(const AcousticScene& scene,
                                                   const Eigen::Vector3d& source_W,
                                                   const std::vector<Eigen::Vector3d>& receivers_W,
                                                   const RayTracingOptions& options);

}  // namespace sonomap::simulation
