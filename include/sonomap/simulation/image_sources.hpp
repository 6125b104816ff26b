#pragma once
// The early, specular part of a room response: image sources (Allen & Berkley 1979; Borish 1984
// for arbitrary planes) of the scene's planes up to an order, each path checked from the
// receiver back to the source: every reflection point must lie on a voxel of its plane and every
// segment must be unobstructed.

#include <vector>

#include <Eigen/Core>

#include "sonomap/simulation/acoustic_scene.hpp"

namespace sonomap::simulation {

struct SpecularPath {
  int order = 0;  ///< reflections (0: the direct sound)
  double distance_m = 0.0;
  double delay_s = 0.0;
  /// Unit vector from the receiver toward where the sound arrives from.
  Eigen::Vector3d arrival_direction = Eigen::Vector3d::Zero();
  Eigen::Vector3d image_source = Eigen::Vector3d::Zero();
  std::vector<int> planes;               ///< planes hit, from the source on
  std::vector<Eigen::Vector3d> points;   ///< reflection points, from the source on
  std::vector<std::uint16_t> materials;  ///< material at each reflection point
  /// Energy at the receiver per band for a source of unit power in each band, relative to
  /// 1 / (4 pi): prod_i (1 - a_i)(1 - s_i) exp(-m d) / (4 pi d^2), as in the energy histograms.
  BandValues energy{};
};

struct ImageSourceOptions {
  int max_order = 3;
  double speed_of_sound_m_s = 343.0;
  BandValues air_attenuation_per_m{};  ///< energy attenuation m per band (0: no air)
};

/// Mirrors `p` in the plane.
[[nodiscard]] Eigen::Vector3d mirror(const Eigen::Vector3d& p, const ScenePlane& plane);

/// The valid specular paths from source to receiver up to options.max_order, by delay. The
/// direct sound is included when it is not blocked.
[[nodiscard]] std::vector<SpecularPath> findSpecularPaths(const AcousticScene& scene,
                                                          const Eigen::Vector3d& source_W,
                                                          const Eigen::Vector3d& receiver_W,
                                                          const ImageSourceOptions& options);

}  // namespace sonomap::simulation
