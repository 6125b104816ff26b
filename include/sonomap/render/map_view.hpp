#pragma once
// Software rendering of a voxel map (no GPU): every occupied voxel is a cube, only the faces that
// border a non-drawn neighbour and face the camera are rasterized, with a z-buffer and Lambert
// shading by face normal. Colored by the voxel's running-mean color or by its material.

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sonomap/core/category.hpp"
#include "sonomap/core/error.hpp"
#include "sonomap/core/image.hpp"
#include "sonomap/render/camera.hpp"

namespace sonomap::map {
class VoxelMap;
struct VoxelView;
}  // namespace sonomap::map

namespace sonomap::render {

enum class MapColoring : std::uint8_t {
  kColor,     ///< running-mean RGB of the points in the voxel (paper Fig. 5c)
  kMaterial,  ///< display color of the voxel's material category (paper Fig. 5d)
};

struct MapViewOptions {
  MapColoring mode = MapColoring::kMaterial;
  /// "Up" of the scene: the height used by hide_above_m, and the camera up of defaultMapCamera.
  Eigen::Vector3d up_W = Eigen::Vector3d::UnitZ();
  /// Voxels whose center is higher than this (dot(center, up_W), metres) are not drawn; NaN: off.
  double hide_above_m = std::numeric_limits<double>::quiet_NaN();
  /// Categories not drawn (by the voxel's material arg-max); the ceiling by default, so that a
  /// room is seen from above like the paper's Fig. 5 c-d. Applies in both modes.
  std::vector<std::uint8_t> hide_categories = {static_cast<std::uint8_t>(Category::kCeiling)};
  Rgb8 background = {255, 255, 255};
  /// Material mode: color of voxels without a category; color mode: of voxels without color.
  Rgb8 unknown_color = {128, 128, 128};
  bool shading = true;
  /// Lambert shading: ambient share and the light direction in the camera frame (x right, y
  /// down, z forward; the vector points towards the light).
  float ambient = 0.5f;
  Eigen::Vector3d light_C = Eigen::Vector3d(-0.25, -0.2, -0.95);

  /// True if a voxel is drawn under these options.
  [[nodiscard]] bool visible(const map::VoxelView& voxel, const Eigen::Vector3d& center_W) const;
};

/// What a render drew.
struct MapViewStats {
  std::size_t drawn_voxels = 0;    ///< voxels passing the filters
  std::size_t hidden_voxels = 0;   ///< occupied voxels removed by hide_above_m / hide_categories
  std::size_t faces = 0;           ///< faces rasterized (exposed, toward the camera, in front)
  std::size_t covered_pixels = 0;  ///< pixels showing a voxel
  /// Drawn voxels per material category (index 8: unknown), for legends.
  std::array<std::size_t, kNumCategories + 1> category_voxels{};
  double milliseconds = 0.0;  ///< wall time of the render
};

/// The rendered image and, per pixel, which category it shows (255: unknown voxel or background)
/// and whether it shows a voxel at all; plus the stats.
struct MapRender {
  Image<Rgb8> image;
  Image<std::uint8_t> category;  ///< material category of the voxel seen at each pixel
  Image<std::uint8_t> covered;   ///< 1 where a voxel is seen, 0 background
  MapViewStats stats;
};

/// Renders `map` seen from `camera`. Errors: invalid camera or options (light direction zero,
/// ambient outside [0, 1], non-finite up).
[[nodiscard]] Expected<MapRender> renderMapView(const map::VoxelMap& map, const Camera& camera,
                                                const MapViewOptions& options = {});

/// Estimates the scene's up direction from the labelled floor (or ceiling) voxels: the normal of
/// their least-squares plane, pointing from the floor towards the other voxels (away from the
/// ceiling). nullopt when fewer than 50 floor and 50 ceiling voxels exist.
[[nodiscard]] std::optional<Eigen::Vector3d> estimateUpAxis(const map::VoxelMap& map);

}  // namespace sonomap::render
