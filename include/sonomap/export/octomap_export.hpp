#pragma once
// OctoMap export: a ColorOcTree (.ot) with every observed voxel's log-odds, so octovis, RViz's
// octomap plugin and octomap_server open sonomap maps. Voxel colors are the mean RGB or the
// material palette (core/category.hpp).

#include <filesystem>

#include "sonomap/core/error.hpp"
#include "sonomap/map/voxel_map.hpp"

namespace sonomap::exporting {

enum class OctomapColoring { kRgb, kMaterial };

struct OctomapExportOptions {
  OctomapColoring coloring = OctomapColoring::kRgb;
  /// Prune equal siblings after building (smaller files, same occupancy).
  bool prune = true;
};

/// True if every observed voxel of `map` has an OctoMap key (+-32768 voxels from the origin), i.e.
/// exportOctomap will not refuse it for its extent.
[[nodiscard]] bool fitsOctomapKeys(const map::VoxelMap& map);

/// Writes `map` as an OctoMap ColorOcTree file atomically. Fails if a key is outside OctoMap's
/// 16-bit key range (+-32768 voxels from the origin).
[[nodiscard]] Status exportOctomap(const map::VoxelMap& map, const std::filesystem::path& path,
                                   const OctomapExportOptions& options = {});

}  // namespace sonomap::exporting
