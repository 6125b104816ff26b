#pragma once
// An acoustic ray followed backwards from a microphone: along a direction of arrival, reflected
// specularly at each surface of the map, as reflection-aware sound source localization uses it
// (a source heard from that direction lies on one of the segments). Each segment reports where it
// ends, on which surface and material, and the share of the energy a sound travelling it would
// keep per band.

#include <vector>

#include <Eigen/Core>

#include "sonomap/simulation/acoustic_scene.hpp"

namespace sonomap::simulation {

struct PathSegment {
  Eigen::Vector3d start_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d end_W = Eigen::Vector3d::Zero();  ///< the reflection point (or where it ends)
  double length_m = 0.0;
  double distance_m = 0.0;  ///< from the microphone to end_W along the path
  bool reflects = false;    ///< ends on a surface (else: left the map, or reached max_distance_m)
  bool escaped = false;     ///< left the map's bounds (a hole in the scan)
  std::uint16_t material = 0;  ///< AcousticScene::materials() index, when it reflects
  std::int32_t plane = -1;     ///< the surface's plane, or -1
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  ///< the surface's, when it reflects
  /// Energy left per band after this segment's reflection (1 at the microphone): the specular
  /// share prod (1 - a)(1 - s) of the reflections so far, times air absorption exp(-m d).
  BandValues energy{};
};

struct ReflectionPathOptions {
  int max_bounces = 3;
  double max_distance_m = 100.0;
  BandValues air_attenuation_per_m{};  ///< energy attenuation m per band (0: no air)
};

/// The direction of azimuth az (from +x toward +y) and elevation el (up from the x-y plane), in
/// degrees, as a unit vector of the map frame.
[[nodiscard]] Eigen::Vector3d directionFromAzimuthElevation(double azimuth_deg,
                                                            double elevation_deg);

/// Follows the ray from origin_W (in air) along `direction` (need not be unit) for up to
/// max_bounces reflections: max_bounces + 1 segments at most. Errors: an origin outside the map
/// or in an occupied voxel, a zero or non-finite direction, bad options.
[[nodiscard]] Expected<std::vector<PathSegment>> traceReflectionPath(
    const AcousticScene& scene, const Eigen::Vector3d& origin_W, const Eigen::Vector3d& direction,
    const ReflectionPathOptions& options = {});

}  // namespace sonomap::simulation
