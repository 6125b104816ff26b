#pragma once
// The room envelope of an incomplete scan: floor, ceiling and walls found as planes in the surface
// voxels, their unobserved parts closed up to where they meet, the closed parts given the material
// observed on the same plane. See docs/acoustics.md ("Envelope").
//
//   floor / ceiling: the lowest up-facing / highest down-facing level of surface voxels that holds
//                    a real share of the horizontal area (table tops and shelves are smaller);
//   walls:           the dominant horizontal axes of the vertical normals (Manhattan world, any
//                    yaw), and per axis direction the outermost wall level: a rectangle;
//   footprint:       the rectangle's columns reachable from the observed free space without
//                    crossing a full-height wall, so L-, U- or T-shaped rooms lose the parts that
//                    their inner walls cut off;
//   envelope:        footprint x (floor, ceiling); its boundary layer is floor, ceiling and walls.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sonomap/acoustics/occupancy_grid.hpp"
#include "sonomap/acoustics/surface_analysis.hpp"
#include "sonomap/core/category.hpp"
#include "sonomap/core/error.hpp"

namespace sonomap::acoustics {

struct EnvelopeOptions {
  /// Close scans that are not closed (VolumeMethod::kObservedFree) with their envelope.
  bool enabled = true;
  /// A plane level counts if it holds at least this share of the area of the largest level of
  /// the same orientation (the floor against table tops, a wall against cabinet fronts).
  double min_level_share = 0.3;
  /// Surface voxels with |n_z| at least this are horizontal (floor, ceiling candidates)...
  double horizontal_min_abs_nz = 0.9;
  /// ... and at most this vertical (wall candidates).
  double vertical_max_abs_nz = 0.3;
  /// A wall voxel belongs to an axis direction if its horizontal normal is this close (cos).
  double wall_direction_min_cos = 0.85;
  /// Columns occupied over this share of the floor-to-ceiling height are walls that cut the
  /// footprint (furniture is lower; a full-height wall separates the legs of an L).
  double full_height_share = 0.6;
  /// Complete the furniture's horizontal cross-sections inside the envelope: the unknown cells
  /// within the bounding rectangle of what was seen of each (a seat behind its chair's back).
  bool complete_objects = true;
  /// Cross-sections whose rectangle is larger than this are left alone (several pieces of
  /// furniture touching, a kitchen counter run with its shadow).
  double object_max_rectangle_m2 = 2.0;
  /// ... and so are those of which less than this share has observed free space right above or
  /// below (not a horizontal surface: the sides of a cabinet, a chair's back).
  double object_min_horizontal_share = 0.3;
};

/// Plane ids of the envelope's boundary cells.
enum EnvelopePlaneId : std::uint8_t {
  kFloorPlane = 0,
  kCeilingPlane = 1,
  kFirstWallPlane = 2,  ///< 2..5: the rectangle's walls, normal (cos, sin)(yaw + k 90 deg)
  kInnerWallPlane = 6,  ///< walls inside the rectangle (the cuts of an L-shaped room)
  kNumEnvelopePlanes = 7,
  kNoPlane = 255,
};

enum class EnvelopeShape : std::uint8_t {
  kRectangle,     ///< the four outermost walls bound the footprint
  kCutRectangle,  ///< full-height walls inside the rectangle cut parts of it off (L shapes...)
};

struct EnvelopePlane {
  std::string name;  ///< "floor", "ceiling", "wall 0" .. "wall 3", "inner walls"
  /// Unit, into the room (zero for the inner walls).
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  double offset_m = 0.0;  ///< the plane normal . p = offset_m (voxel centres of its layer)
  std::size_t observed_cells = 0;
  std::size_t inferred_cells = 0;
};

/// What the envelope is (for reports).
struct EnvelopeSummary {
  std::array<EnvelopePlane, kNumEnvelopePlanes> planes;
  EnvelopeShape shape = EnvelopeShape::kRectangle;
  double yaw_deg = 0.0;              ///< of the first wall's normal, from +x
  double floor_z_m = 0.0;            ///< voxel centres of the floor layer
  double ceiling_z_m = 0.0;          ///< voxel centres of the ceiling layer
  double footprint_area_m2 = 0.0;    ///< (interior columns + half the wall ring) * res^2
  std::size_t inferred_unknown = 0;  ///< inferred cells on planes without an observed material
  std::size_t object_cells = 0;      ///< furniture cells added by completing cross-sections
};

struct RoomEnvelope {
  /// The scan closed by the envelope: outside the envelope unknown, its unobserved boundary
  /// occupied (with the inferred material), its interior free (enclosed solid pockets aside).
  OccupancyGrid closed;
  /// Per cell of `closed`: 1 where the envelope added an occupied boundary cell.
  std::vector<std::uint8_t> inferred;
  EnvelopeSummary summary;
};

/// Finds the envelope of `grid` from its surfaces (analyzeSurfaces(grid)). Errors: no floor, no
/// ceiling, a wall direction without walls, no observed free space inside.
[[nodiscard]] Expected<RoomEnvelope> buildRoomEnvelope(const OccupancyGrid& grid,
                                                       const SurfaceSummary& surfaces,
                                                       const EnvelopeOptions& options = {});

/// Areas of the closed scan's surfaces (analyzeSurfaces(envelope.closed)), split into what was
/// observed and what the envelope inferred.
struct EnvelopeAreas {
  std::array<double, kNumCategories> observed_by_category_m2{};
  std::array<double, kNumCategories> inferred_by_category_m2{};
  double observed_unknown_m2 = 0.0;
  double inferred_unknown_m2 = 0.0;
  double observed_m2 = 0.0;
  double inferred_m2 = 0.0;
};
[[nodiscard]] EnvelopeAreas splitEnvelopeAreas(const RoomEnvelope& envelope,
                                               const SurfaceSummary& closed_surfaces);

}  // namespace sonomap::acoustics
