#pragma once
// Surfaces and volume of a voxel map, for room acoustics.
//
// Surface voxel: an occupied voxel with at least one observed-free 6-neighbour; each such
// neighbour is an exposed face. The surface is taken to pass through the middle of the occupied
// boundary layer (a scanned surface point lies somewhere inside its voxel; a conservatively
// voxelized mesh touches its voxels), and area and volume are measured there:
//   area   = sum over exposed faces of res^2 |n . e_face|                (projected-area
//   accounting)
//          + sum over face edges of +-(res/2) res |n . e_face|            (half-voxel offset at
//          edges)
//   volume = res^3 (interior voxels + exposed-to-interior faces / 2)     (half the boundary layer)
// with n the voxel's local normal (PCA over nearby surface voxels). See docs/acoustics.md.

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "sonomap/acoustics/occupancy_grid.hpp"
#include "sonomap/core/category.hpp"
#include "sonomap/map/voxel_map.hpp"

namespace sonomap::acoustics {

struct SurfaceOptions {
  /// Neighbourhood radius of the normal estimate, in voxels (Euclidean, on the surface voxels).
  double normal_radius_voxels = 2.5;
  /// Apply the half-voxel edge offset to the area (see the header comment). Off: the area of the
  /// free-space boundary faces, projected.
  bool edge_offset = true;
};

struct SurfaceVoxel {
  map::VoxelKey key;
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();  ///< unit, toward observed free space
  float area_m2 = 0.0f;
  std::uint8_t category = kUnknownLabel;  ///< histogram arg-max; 255 unknown
  std::uint8_t exposed = 0;               ///< bit d: face kFaceDirections[d] borders free space
};

struct SurfaceSummary {
  double resolution_m = 0.0;
  std::vector<SurfaceVoxel> voxels;
  std::array<double, kNumCategories> area_by_category_m2{};
  double unknown_area_m2 = 0.0;  ///< surface voxels without a known category
  double total_area_m2 = 0.0;
  std::size_t exposed_faces = 0;
  double staircase_area_m2 = 0.0;  ///< exposed faces * res^2, uncorrected (for comparison)
};

/// Finds the surface voxels of `grid` with normals and areas.
[[nodiscard]] SurfaceSummary analyzeSurfaces(const OccupancyGrid& grid,
                                             const SurfaceOptions& options = {});

enum class VolumeMethod : std::uint8_t {
  kEnclosed,      ///< interior bounded by surfaces (the room is closed at this resolution)
  kObservedFree,  ///< no enclosed interior: the observed free voxels
  kEnvelope,      ///< not closed: the envelope of floor, ceiling and walls (room_envelope.hpp)
};

struct VolumeSummary {
  double observed_free_m3 = 0.0;  ///< free voxels * res^3
  /// Non-occupied voxels not reachable from outside the map's bounds (6-connected) that are
  /// connected to an observed-free voxel, plus half of the boundary layer; 0 if not closed.
  double enclosed_m3 = 0.0;
  std::size_t interior_voxels = 0;
  std::size_t interior_faces = 0;  ///< faces between an occupied voxel and the interior
  /// The enclosed volume of the scan closed by its envelope; 0 unless method is kEnvelope.
  double envelope_m3 = 0.0;
  VolumeMethod method = VolumeMethod::kObservedFree;
  /// The room volume: enclosed_m3 if the map is closed (the enclosed interior holds at least
  /// half of the observed free volume; smaller closed pockets are not the room), else
  /// observed_free_m3.
  double volume_m3 = 0.0;
};

/// Volume of the observed free space and of the enclosed interior.
[[nodiscard]] VolumeSummary analyzeVolume(const OccupancyGrid& grid);

/// The interior mask used by analyzeVolume (1 = interior cell), exposed for the voxelizer.
[[nodiscard]] std::vector<std::uint8_t> enclosedInterior(const OccupancyGrid& grid);

}  // namespace sonomap::acoustics
