#pragma once
// OctoMap as a test oracle: the real library's insertPointCloud on the same clouds, and helpers
// to compare its leaves with a sonomap VoxelMap key for key.

#include <cstdint>
#include <map>
#include <memory>

#include <octomap/OcTree.h>

#include "sonomap/core/point_cloud.hpp"
#include "sonomap/export/octomap_compat.hpp"
#include "sonomap/map/voxel_map.hpp"

namespace sonomap::test {

using exporting::kOctomapKeyOffset;
using exporting::makeOcTree;
using exporting::octomapVoxels;

inline octomap::Pointcloud toOctomap(const PointCloud& cloud) {
  octomap::Pointcloud pc;
  pc.reserve(cloud.size());
  for (const auto& p : cloud.points) pc.push_back(p.x(), p.y(), p.z());
  return pc;
}

/// Every observed voxel of the map, key -> log-odds.
inline std::map<map::VoxelKey, float> sonomapVoxels(const map::VoxelMap& m) {
  std::map<map::VoxelKey, float> voxels;
  m.forEachObserved([&](const map::VoxelView& v) { voxels[v.key] = v.log_odds; });
  return voxels;
}

/// Voxels whose log-odds differ between the map and the OcTree (exact float comparison), plus
/// the difference in the number of observed voxels: 0 when the two maps are the same.
inline std::size_t logOddsMismatches(const map::VoxelMap& ours, const octomap::OcTree& theirs) {
  const auto a = sonomapVoxels(ours);
  const auto b = octomapVoxels(theirs);
  std::size_t differ = a.size() > b.size() ? a.size() - b.size() : b.size() - a.size();
  for (const auto& [key, value] : b) {
    const auto it = a.find(key);
    if (it == a.end() || it->second != value) ++differ;
  }
  return differ;
}

struct OccupancyAgreement {
  std::size_t ours_occupied = 0;
  std::size_t theirs_occupied = 0;
  std::size_t both_occupied = 0;
  [[nodiscard]] double iou() const {
    const std::size_t uni = ours_occupied + theirs_occupied - both_occupied;
    return uni == 0 ? 1.0 : static_cast<double>(both_occupied) / static_cast<double>(uni);
  }
};

/// Occupied-voxel agreement between a VoxelMap and an OcTree (threshold of each).
inline OccupancyAgreement compareOccupied(const map::VoxelMap& ours,
                                          const octomap::OcTree& theirs) {
  OccupancyAgreement a;
  const auto theirs_voxels = octomapVoxels(theirs);
  const float threshold = theirs.getOccupancyThresLog();
  for (const auto& [key, value] : theirs_voxels) {
    if (value < threshold) continue;
    ++a.theirs_occupied;
    if (ours.occupancyAt(key) == map::Occupancy::kOccupied) ++a.both_occupied;
  }
  ours.forEachOccupied([&](const map::VoxelView&) { ++a.ours_occupied; });
  return a;
}

}  // namespace sonomap::test
