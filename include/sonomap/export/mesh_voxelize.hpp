#pragma once
// Builds a voxel map from a triangle mesh whose faces carry material names, so that designed
// rooms and CAD models are analysed exactly like scanned ones.
//
// Occupied: every voxel a triangle overlaps (exact separating-axis triangle/box test,
// Akenine-Moeller 2001; boxes half-open [k res, (k+1) res) so a wall lying exactly on a voxel
// boundary marks one layer, not two). Free: the enclosed interior (largest non-occupied
// component not connected to the outside of the bounds, or the one containing a seed).
// The map stores categories, so a mesh material name must be a category name ("wall") or the
// material assigned to a category ("concrete" -> wall).

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sonomap/acoustics/material_database.hpp"
#include "sonomap/export/mesh_io.hpp"
#include "sonomap/map/voxel_map.hpp"

namespace sonomap::exporting {

struct VoxelizeOptions {
  double resolution_m = 0.05;
  /// Metres per mesh unit (0.001 for a mesh in millimetres).
  double scale_m_per_unit = 1.0;
  /// Used for faces whose material name resolves to nothing (and for faces without one); empty:
  /// such faces are an error.
  std::string default_material;
  /// Mark the enclosed interior observed-free (needed for surface detection).
  bool fill_interior = true;
  /// A point inside the room: fill the component containing it instead of the largest one.
  std::optional<Eigen::Vector3d> seed_W;
  /// Also mark the outside (within the bounds) free, for single objects rather than rooms.
  bool outside_free = false;
  /// Without a seed, the largest enclosed component is the room only if it fills at least this
  /// fraction of the mesh's bounding box; else the mesh is reported as not closed.
  double min_room_fraction = 0.25;
  /// Refuse meshes whose bounds need a denser grid than this (the analysis' grid limit).
  std::size_t max_grid_voxels = 600'000'000;
  /// Refuse meshes whose surface would occupy more voxels than this (~50 bytes each).
  std::size_t max_surface_voxels = 50'000'000;
  map::OccupancyOptions occupancy;
};

struct VoxelizeStats {
  std::size_t triangles = 0;
  std::size_t degenerate_triangles = 0;  ///< zero area, skipped
  std::size_t occupied_voxels = 0;
  std::size_t interior_voxels = 0;  ///< marked free
  std::size_t outside_voxels = 0;   ///< marked free with outside_free
  std::size_t enclosed_components = 0;
  /// Per mesh material name: the category it was resolved to.
  std::vector<std::pair<std::string, std::uint8_t>> material_categories;
};

struct VoxelizedMesh {
  map::VoxelMap map;
  VoxelizeStats stats;
};

/// The category a mesh material name stands for: a category name, else the first category
/// assigned that material (names compared with normalizedMaterialName). nullopt if neither.
[[nodiscard]] std::optional<std::uint8_t> categoryForMaterialName(
    const std::string& name, const acoustics::MaterialAssignment& assignment);

/// Exact triangle / axis-aligned box overlap (separating axis theorem), box = center +- half.
/// Faces of the box along the axes are half-open: [center - half, center + half).
[[nodiscard]] bool triangleOverlapsBox(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                       const Eigen::Vector3d& c, const Eigen::Vector3d& center,
                                       double half);

[[nodiscard]] Expected<VoxelizedMesh> voxelizeMesh(const TriangleMesh& mesh,
                                                   const acoustics::MaterialAssignment& assignment,
                                                   const VoxelizeOptions& options = {});

}  // namespace sonomap::exporting
