#pragma once
// The geometry that sound sees in a map: a dense occupancy grid (occupied voxels reflect, the rest
// is air), each surface voxel with its material's absorption and scattering and a reflection
// normal, and the planes the surface voxels form (for image sources).
//
// The surface lies where the map puts it within the occupied boundary layer, as in the acoustic
// analysis (acoustics/surface_analysis.hpp): at each voxel's surface position, or in the middle
// of the voxel where the map does not know it (a voxel face is then half a voxel in front of it).
// Image sources reflect on planes fitted through those positions; rays reflect at the faces (so
// they never run inside a wall) and add the way from the face to the surface, in and out, to
// their path (ray_tracing.cpp), so that their free paths are those of the room the analysis
// measures.

#include <algorithm>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sonomap/acoustics/material_database.hpp"
#include "sonomap/acoustics/occupancy_grid.hpp"
#include "sonomap/acoustics/room_envelope.hpp"
#include "sonomap/acoustics/surface_analysis.hpp"
#include "sonomap/core/error.hpp"
#include "sonomap/map/voxel_map.hpp"

namespace sonomap::simulation {

using acoustics::BandValues;
using acoustics::kNumAnalysisBands;

struct SceneOptions {
  acoustics::OccupancyGridOptions grid;
  acoustics::SurfaceOptions surfaces;
  /// A scan that is not closed is closed by its room envelope (acoustics/room_envelope.hpp), so
  /// that rays do not leave through the holes of the scan; off: holes let sound out.
  acoustics::EnvelopeOptions envelope;
  /// Scattering coefficient of materials without scattering data (ISO 17497-1 s; 0 specular,
  /// 1 Lambertian). 0.1 is the usual choice for plane, smooth room surfaces.
  double default_scattering = 0.1;
  /// Material of surfaces without a known category; empty: the area-weighted mean absorption of
  /// the known surfaces.
  std::string unknown_material;
  /// Planes: surface voxels whose normals are within this angle of the plane's, ...
  double plane_max_angle_deg = 15.0;
  /// ... and whose centres are within this distance of it, in voxels.
  double plane_max_distance_voxels = 0.5;
  /// Smaller groups are not planes (they reflect in the ray tracer only).
  std::size_t plane_min_voxels = 25;
  /// Refuse grids with more cells than this (memory: about 11 bytes per cell).
  std::size_t max_cells = 300'000'000;

  [[nodiscard]] Status validate() const;
};

/// A material as the simulation uses it.
struct SceneMaterial {
  std::string name;
  BandValues absorption{};  ///< random-incidence absorption, 125 Hz - 4 kHz
  double scattering = 0.1;  ///< mean over the bands the material has (default otherwise)
};

/// A plane through the centres of its surface voxels: points x with normal . x = offset_m.
struct ScenePlane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit, toward the room
  double offset_m = 0.0;
  std::size_t voxels = 0;
  double area_m2 = 0.0;
  std::uint16_t material = 0;  ///< the most common material on it (for reports)
};

/// What a traced ray reports.
struct GridHit {
  bool hit = false;      ///< it reached an occupied cell
  bool escaped = false;  ///< it left the map's bounds
  double distance_m = 0.0;
  std::size_t cell = 0;    ///< the occupied cell hit
  std::size_t before = 0;  ///< the last air cell before it (the start cell of the next ray)
  int axis = 0;            ///< axis of the face it entered through
  int step = 0;            ///< +1 / -1: the direction it crossed that face in
};

class AcousticScene {
 public:
  /// Builds the scene of `map` with `assignment`'s materials from `database`. Errors: empty map,
  /// too large a grid, a missing material, bad options.
  [[nodiscard]] static Expected<AcousticScene> build(
      const map::VoxelMap& map, const acoustics::MaterialDatabase& database,
      const acoustics::MaterialAssignment& assignment, const SceneOptions& options = {});

  [[nodiscard]] const acoustics::OccupancyGrid& grid() const { return grid_; }
  [[nodiscard]] double resolution_m() const { return grid_.resolution_m(); }
  [[nodiscard]] const std::vector<SceneMaterial>& materials() const { return materials_; }
  [[nodiscard]] const std::vector<ScenePlane>& planes() const { return planes_; }
  /// Material index of an occupied cell (categories 0-7 map to their assigned material; index
  /// kNumCategories is the unknown surfaces' material).
  [[nodiscard]] std::uint16_t materialOf(std::size_t cell) const;
  /// Plane of an occupied cell, or -1.
  [[nodiscard]] std::int32_t planeOf(std::size_t cell) const { return plane_of_cell_[cell]; }
  /// True if the occupied `cell` is part of `plane`: one of its cells, or a cell of no plane next
  /// to one (the edge and corner voxels where two walls meet touch no air, so belong to none).
  [[nodiscard]] bool partOfPlane(std::size_t cell, std::int32_t plane) const;
  /// The normal a ray entering `cell` through face (axis, step) reflects about: the cell's plane
  /// normal when it faces the ray, else its surface normal when close to the face's, else the
  /// face normal.
  [[nodiscard]] Eigen::Vector3d reflectionNormal(std::size_t cell, int axis, int step) const;

  /// Continuous grid coordinates of a world point (cell i spans [i, i + 1) on each axis).
  [[nodiscard]] Eigen::Vector3d gridCoordinates(const Eigen::Vector3d& p_W) const;
  /// The cell holding p_W; false outside the grid.
  [[nodiscard]] bool cellOfPoint(const Eigen::Vector3d& p_W, std::size_t& cell) const;
  [[nodiscard]] Eigen::Vector3d cellCenter(std::size_t cell) const;
  /// Depth of occupied `cell`'s surface behind the face a ray moving along `axis` in direction
  /// `step` (+-1) enters through, along that axis (0 to one voxel; half a voxel where unknown).
  [[nodiscard]] double surfaceDepth_m(std::size_t cell, int axis, int step) const {
    const double res = grid_.resolution_m();
    return std::clamp(res * (0.5 + step * grid_.surfaceOffset(cell, axis)), 0.0, res);
  }
  /// Traces from origin_W (inside `start_cell`, or on its boundary) along the unit direction
  /// `dir` to the first occupied cell, at most max_distance_m. The start cell is not tested.
  [[nodiscard]] GridHit trace(const Eigen::Vector3d& origin_W, const Eigen::Vector3d& dir,
                              std::size_t start_cell, double max_distance_m) const;
  /// True if p_W is in front of (or on) the surface of the occupied `cell`: its plane, or for an
  /// edge or corner cell the planes of its neighbours. False for cells of no plane.
  [[nodiscard]] bool inFrontOfSurface(std::size_t cell, const Eigen::Vector3d& p_W) const;
  /// True if the segment a -> b crosses no surface: every occupied cell on it is part of plane_a
  /// or plane_b (the reflection points' own surfaces; -1: none), or has the segment in front of
  /// its surface.
  [[nodiscard]] bool segmentClear(const Eigen::Vector3d& a_W, const Eigen::Vector3d& b_W,
                                  std::int32_t plane_a, std::int32_t plane_b) const;

  /// The room volume and surface area the acoustic analysis finds (for Eyring references).
  [[nodiscard]] const acoustics::VolumeSummary& volume() const { return volume_; }
  [[nodiscard]] double surfaceArea_m2() const { return surface_area_m2_; }
  /// How the scene was closed: "closed" (the map was), "envelope" (closed by the room envelope,
  /// inferredCells() cells added) or "open: <why the envelope failed or was off>".
  [[nodiscard]] const std::string& closure() const { return closure_; }
  [[nodiscard]] std::size_t inferredCells() const { return inferred_cells_; }

 private:
  acoustics::OccupancyGrid grid_;
  std::vector<SceneMaterial> materials_;
  std::vector<ScenePlane> planes_;
  std::vector<std::int32_t> surface_of_cell_;  ///< index into surface_normals_, or -1
  std::vector<std::int32_t> plane_of_cell_;    ///< -1: no plane
  std::vector<Eigen::Vector3f> surface_normals_;
  /// Chebyshev distance (in cells, capped at 255) to the nearest occupied or shell cell: a ray in
  /// a cell of distance d can jump d - 1 cells in any direction without missing a surface.
  std::vector<std::uint8_t> clearance_;
  acoustics::VolumeSummary volume_;
  double surface_area_m2_ = 0.0;
  std::string closure_;
  std::size_t inferred_cells_ = 0;
  Eigen::Vector3d origin_m_ = Eigen::Vector3d::Zero();  ///< world position of cell (0,0,0)'s corner
};

}  // namespace sonomap::simulation
