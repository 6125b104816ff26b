#include "sonomap/simulation/image_sources.hpp"

#include <algorithm>
#include <cmath>

namespace sonomap::simulation {
namespace {

struct Search {
  const AcousticScene& scene;
  const Eigen::Vector3d& source;
  const Eigen::Vector3d& receiver;
  const ImageSourceOptions& options;
  std::vector<int> sequence;            // planes from the source on
  std::vector<Eigen::Vector3d> images;  // images[k]: after sequence[0..k]
  std::vector<SpecularPath> paths;
  std::vector<Eigen::Vector3d> points;  // scratch: reflection points, receiver side first
  std::vector<std::uint16_t> materials;

  /// Reflection point of the segment from -> image on `plane`'s surface voxels, or false.
  bool reflectionPoint(const Eigen::Vector3d& from, const Eigen::Vector3d& image, int plane_id,
                       Eigen::Vector3d& point, std::uint16_t& material) const {
    const ScenePlane& plane = scene.planes()[static_cast<std::size_t>(plane_id)];
    const double side_from = plane.normal.dot(from) - plane.offset_m;
    const double side_image = plane.normal.dot(image) - plane.offset_m;
    if (!(side_from > 0 && side_image < 0)) return false;
    point = from + (side_from / (side_from - side_image)) * (image - from);
    // The point must lie on the plane's real extent: a cell of the plane at it, or half a voxel
    // in front of or behind it (the fit passes within that of the voxel centres).
    const double half = 0.5 * scene.resolution_m();
    for (const double offset : {0.0, -half, half}) {
      std::size_t cell = 0;
      if (scene.cellOfPoint(point + offset * plane.normal, cell) &&
          scene.partOfPlane(cell, plane_id)) {
        material = scene.materialOf(cell);
        return true;
      }
    }
    return false;
  }

  /// Checks the path of the current image sequence and records it.
  void tryPath() {
    const int order = static_cast<int>(sequence.size());
    const Eigen::Vector3d& image = order == 0 ? source : images.back();
    points.clear();
    materials.clear();
    Eigen::Vector3d from = receiver;
    int from_plane = -1;
    for (int k = order - 1; k >= 0; --k) {
      Eigen::Vector3d point;
      std::uint16_t material = 0;
      if (!reflectionPoint(from, images[static_cast<std::size_t>(k)], sequence[k], point, material))
        return;
      if (!scene.segmentClear(from, point, from_plane, sequence[k])) return;
      points.push_back(point);
      materials.push_back(material);
      from = point;
      from_plane = sequence[k];
    }
    if (!scene.segmentClear(from, source, from_plane, -1)) return;

    SpecularPath path;
    path.order = order;
    path.image_source = image;
    path.distance_m = (image - receiver).norm();
    if (path.distance_m <= 0) return;
    path.delay_s = path.distance_m / options.speed_of_sound_m_s;
    const Eigen::Vector3d first = points.empty() ? source : points.front();
    path.arrival_direction = (first - receiver).normalized();
    path.planes = sequence;
    path.points.assign(points.rbegin(), points.rend());
    path.materials.assign(materials.rbegin(), materials.rend());
    const double spreading = 1.0 / (4.0 * M_PI * path.distance_m * path.distance_m);
    for (int b = 0; b < kNumAnalysisBands; ++b) {
      double e = spreading * std::exp(-options.air_attenuation_per_m[b] * path.distance_m);
      for (const std::uint16_t m : path.materials) {
        const SceneMaterial& mat = scene.materials()[m];
        e *= (1.0 - mat.absorption[b]) * (1.0 - mat.scattering);
      }
      path.energy[b] = e;
    }
    paths.push_back(std::move(path));
  }

  void descend() {
    tryPath();
    if (static_cast<int>(sequence.size()) >= options.max_order) return;
    // A copy: pushing onto `images` below may move its elements.
    const Eigen::Vector3d current = sequence.empty() ? source : images.back();
    const int planes = static_cast<int>(scene.planes().size());
    for (int p = 0; p < planes; ++p) {
      if (!sequence.empty() && sequence.back() == p) continue;
      const ScenePlane& plane = scene.planes()[static_cast<std::size_t>(p)];
      // Only a source in front of a plane has an image in it (Borish's validity test).
      if (plane.normal.dot(current) - plane.offset_m <= 0) continue;
      sequence.push_back(p);
      images.push_back(mirror(current, plane));
      descend();
      sequence.pop_back();
      images.pop_back();
    }
  }
};

}  // namespace

Eigen::Vector3d mirror(const Eigen::Vector3d& p, const ScenePlane& plane) {
  return p - 2.0 * (plane.normal.dot(p) - plane.offset_m) * plane.normal;
}

std::vector<SpecularPath> findSpecularPaths(const AcousticScene& scene,
                                            const Eigen::Vector3d& source_W,
                                            const Eigen::Vector3d& receiver_W,
                                            const ImageSourceOptions& options) {
  Search search{scene, source_W, receiver_W, options, {}, {}, {}, {}, {}};
  search.descend();
  std::stable_sort(
      search.paths.begin(), search.paths.end(),
      [](const SpecularPath& a, const SpecularPath& b) { return a.delay_s < b.delay_s; });
  return std::move(search.paths);
}

}  // namespace sonomap::simulation
