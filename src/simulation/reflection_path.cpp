#include "sonomap/simulation/reflection_path.hpp"

#include <algorithm>
#include <cmath>

namespace sonomap::simulation {

Eigen::Vector3d directionFromAzimuthElevation(double azimuth_deg, double elevation_deg) {
  const double az = azimuth_deg * M_PI / 180.0, el = elevation_deg * M_PI / 180.0;
  return {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
}

Expected<std::vector<PathSegment>> traceReflectionPath(const AcousticScene& scene,
                                                       const Eigen::Vector3d& origin_W,
                                                       const Eigen::Vector3d& direction,
                                                       const ReflectionPathOptions& options) {
  if (options.max_bounces < 0 || options.max_bounces > 1000)
    return makeError("bounces {} must be in [0, 1000]", options.max_bounces);
  if (!(options.max_distance_m > 0 && std::isfinite(options.max_distance_m)))
    return makeError("maximum distance {} m must be positive", options.max_distance_m);
  if (!direction.allFinite() || direction.norm() < 1e-12)
    return makeError("the direction must be a finite, non-zero vector");
  std::size_t cell = 0;
  if (!origin_W.allFinite() || !scene.cellOfPoint(origin_W, cell) || scene.grid().onShell(cell))
    return makeError("the start ({}, {}, {}) is outside the map", origin_W.x(), origin_W.y(),
                     origin_W.z());
  if (scene.grid().occupied(cell))
    return makeError("the start ({}, {}, {}) is inside an occupied voxel", origin_W.x(),
                     origin_W.y(), origin_W.z());

  std::vector<PathSegment> path;
  Eigen::Vector3d start = origin_W, dir = direction.normalized();
  Eigen::Vector3d trace_from = origin_W;  // where the grid traversal starts (in air)
  double distance = 0.0;
  BandValues energy;
  energy.fill(1.0);
  for (int bounce = 0; bounce <= options.max_bounces; ++bounce) {
    const double along_start = (trace_from - start).dot(dir);  // >= 0: trace_from is on the ray
    const GridHit hit =
        scene.trace(trace_from, dir, cell, options.max_distance_m - distance - along_start);
    PathSegment s;
    s.start_W = start;
    if (!hit.hit) {
      s.end_W = trace_from + hit.distance_m * dir;
      s.escaped = hit.escaped;
    } else {
      // Reflect on the surface, which lies behind the face (acoustic_scene.hpp): on the cell's
      // plane if the ray reflects about it, else at the cell's surface depth behind the face.
      const Eigen::Vector3d face_point = trace_from + hit.distance_m * dir;
      const Eigen::Vector3d n = scene.reflectionNormal(hit.cell, hit.axis, hit.step);
      double behind = scene.surfaceDepth_m(hit.cell, hit.axis, hit.step) /
                      std::max(1e-6, std::abs(dir[hit.axis]));
      const std::int32_t plane = scene.planeOf(hit.cell);
      if (plane >= 0) {
        const ScenePlane& p = scene.planes()[static_cast<std::size_t>(plane)];
        if (p.normal.dot(n) > 1.0 - 1e-12 && p.normal.dot(dir) < -1e-12)
          behind = (p.offset_m - p.normal.dot(face_point)) / p.normal.dot(dir);
      }
      behind = std::clamp(behind, 0.0, 5.0 * scene.resolution_m());  // grazing: stay near
      s.end_W = face_point + behind * dir;
      s.reflects = true;
      s.material = scene.materialOf(hit.cell);
      s.plane = plane;
      s.normal = n;
    }
    s.length_m = (s.end_W - s.start_W).norm();
    distance += s.length_m;
    s.distance_m = distance;
    if (s.reflects) {
      const SceneMaterial& m = scene.materials()[s.material];
      for (int b = 0; b < kNumAnalysisBands; ++b)
        energy[b] *= (1.0 - m.absorption[b]) * (1.0 - m.scattering);
    }
    for (int b = 0; b < kNumAnalysisBands; ++b)
      s.energy[b] = energy[b] * std::exp(-options.air_attenuation_per_m[b] * distance);
    path.push_back(s);
    if (!s.reflects || distance >= options.max_distance_m) break;
    // The next segment: from the reflection point; its traversal starts where it crosses back
    // through the face into air (in the cell the ray came from, if that is where it comes out).
    Eigen::Vector3d out = dir - 2.0 * dir.dot(s.normal) * s.normal;
    if (out[hit.axis] * hit.step >= 0) out[hit.axis] = -out[hit.axis];
    out.normalize();
    const Eigen::Vector3d face_point = trace_from + hit.distance_m * dir;
    const double back =
        std::abs((face_point - s.end_W)[hit.axis]) / std::max(1e-6, std::abs(out[hit.axis]));
    Eigen::Vector3d exit = s.end_W + back * out;
    exit[hit.axis] -= hit.step * 1e-9 * scene.resolution_m();
    std::size_t exit_cell = 0;
    if (scene.cellOfPoint(exit, exit_cell) && !scene.grid().occupied(exit_cell)) {
      trace_from = exit;
      cell = exit_cell;
    } else {  // the way out crosses another surface's voxel: leave from the face instead
      trace_from = face_point;
      trace_from[hit.axis] -= hit.step * 1e-9 * scene.resolution_m();
      cell = hit.before;
    }
    start = s.end_W;
    dir = out;
  }
  return path;
}

}  // namespace sonomap::simulation
