#include "sonomap/export/octomap_export.hpp"

#include <octomap/ColorOcTree.h>

#include "sonomap/core/atomic_file.hpp"
#include "sonomap/core/category.hpp"
#include "sonomap/export/octomap_compat.hpp"

namespace sonomap::exporting {
namespace {
constexpr std::int32_t kKeyOffset = kOctomapKeyOffset;

bool inOctomapRange(const map::VoxelKey& k) {
  const auto ok = [](std::int32_t v) { return v >= -kKeyOffset && v < kKeyOffset; };
  return ok(k.x) && ok(k.y) && ok(k.z);
}
}  // namespace

bool fitsOctomapKeys(const map::VoxelMap& map) {
  bool fits = true;
  map.forEachObserved([&](const map::VoxelView& v) { fits = fits && inOctomapRange(v.key); });
  return fits;
}

Status exportOctomap(const map::VoxelMap& map, const std::filesystem::path& path,
                     const OctomapExportOptions& options) {
  octomap::ColorOcTree tree(map.resolution_m());
  const map::OccupancyOptions& o = map.options().occupancy;
  tree.setProbHit(o.prob_hit);
  tree.setProbMiss(o.prob_miss);
  tree.setClampingThresMin(o.clamp_min);
  tree.setClampingThresMax(o.clamp_max);
  tree.setOccupancyThres(o.occupancy_threshold);

  std::optional<map::VoxelKey> out_of_range;
  map.forEachObserved([&](const map::VoxelView& v) {
    if (!inOctomapRange(v.key)) {
      out_of_range = v.key;
      return;
    }
    const octomap::OcTreeKey key(static_cast<octomap::key_type>(v.key.x + kKeyOffset),
                                 static_cast<octomap::key_type>(v.key.y + kKeyOffset),
                                 static_cast<octomap::key_type>(v.key.z + kKeyOffset));
    octomap::ColorOcTreeNode* node = tree.setNodeValue(key, v.log_odds, /*lazy_eval=*/true);
    if (node != nullptr && v.attributes != nullptr) {
      const Rgb8 c =
          options.coloring == OctomapColoring::kMaterial ? categoryColor(v.material()) : v.color();
      node->setColor(c.r, c.g, c.b);
    }
  });
  if (out_of_range) {
    return makeError(
        "{}: voxel ({}, {}, {}) is outside OctoMap's key range (+-32768 voxels); use a coarser "
        "resolution or a map closer to the origin",
        path.string(), out_of_range->x, out_of_range->y, out_of_range->z);
  }
  // ColorOcTree::updateInnerOccupancy dereferences the root without checking it (liboctomap
  // 1.9): an empty map (e.g. frames without valid depth) would crash there.
  if (tree.size() > 0) {
    tree.updateInnerOccupancy();
    if (options.prune) tree.prune();
  }
  return writeFileAtomically(path, [&](std::ostream& out) -> Status {
    if (!tree.write(out))
      return makeError("{}: OctoMap failed to serialize the tree", path.string());
    return {};
  });
}

}  // namespace sonomap::exporting
