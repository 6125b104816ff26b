#include "sonomap/acoustics/occupancy_grid.hpp"

#include <algorithm>
#include <limits>

namespace sonomap::acoustics {

Expected<OccupancyGrid> OccupancyGrid::build(const map::VoxelMap& map,
                                             const OccupancyGridOptions& options) {
  // Bounds over the blocks (not voxels): coarser by < 8 voxels per side, but one cheap pass.
  bool any = false;
  map::VoxelKey lo{std::numeric_limits<int>::max(), std::numeric_limits<int>::max(),
                   std::numeric_limits<int>::max()};
  map::VoxelKey hi{std::numeric_limits<int>::min(), std::numeric_limits<int>::min(),
                   std::numeric_limits<int>::min()};
  map.forEachBlock([&](const map::VoxelKey& b, const map::VoxelBlock& block) {
    if (!block.observed.any()) return;
    any = true;
    lo = {std::min(lo.x, b.x), std::min(lo.y, b.y), std::min(lo.z, b.z)};
    hi = {std::max(hi.x, b.x), std::max(hi.y, b.y), std::max(hi.z, b.z)};
  });
  if (!any) return makeError("the map has no observed voxels");
  OccupancyGrid g;
  g.resolution_m_ = map.resolution_m();
  // One voxel of unknown padding on every side, so that the outside is connected.
  g.origin_ = {lo.x * map::kBlockSize - 1, lo.y * map::kBlockSize - 1, lo.z * map::kBlockSize - 1};
  g.dims_ = {(hi.x - lo.x + 1) * map::kBlockSize + 2, (hi.y - lo.y + 1) * map::kBlockSize + 2,
             (hi.z - lo.z + 1) * map::kBlockSize + 2};
  const double total = static_cast<double>(g.dims_[0]) * g.dims_[1] * g.dims_[2];
  // Flood fills keep 32-bit cell indices.
  if (total > static_cast<double>(std::min<std::size_t>(options.max_voxels, 4'000'000'000))) {
    return makeError(
        "the map's bounding box ({} x {} x {} voxels at {} m) exceeds the analysis limit of {} "
        "voxels",
        g.dims_[0], g.dims_[1], g.dims_[2], g.resolution_m_, options.max_voxels);
  }
  g.state_.assign(static_cast<std::size_t>(total), kUnknown);
  g.category_.assign(static_cast<std::size_t>(total), kUnknownLabel);
  // Surface positions only when some voxel has one (maps before file version 3 have none).
  bool any_surface = false;
  map.forEachBlock([&](const map::VoxelKey&, const map::VoxelBlock& block) {
    for (const auto& a : block.attributes) any_surface = any_surface || a.surface_count > 0;
  });
  if (any_surface) g.surface_.assign(static_cast<std::size_t>(total), {});
  // Block by block over the observed bits: no per-voxel hash lookup or view construction.
  const auto& model = map.model();
  const std::ptrdiff_t sy = g.stride(0, 1, 0), sz = g.stride(0, 0, 1);
  map.forEachBlock([&](const map::VoxelKey& b, const map::VoxelBlock& block) {
    const std::size_t base =
        g.index(b.x * map::kBlockSize - g.origin_.x, b.y * map::kBlockSize - g.origin_.y,
                b.z * map::kBlockSize - g.origin_.z);
    block.forEachObserved([&](int i, float log_odds) {
      const std::size_t cell =
          base + static_cast<std::size_t>((i & (map::kBlockSize - 1)) +
                                          ((i >> map::kBlockBits) & (map::kBlockSize - 1)) * sy +
                                          (i >> (2 * map::kBlockBits)) * sz);
      if (model.occupied(log_odds)) {
        g.state_[cell] = kOccupied;
        const map::VoxelAttributes* a = block.findAttributes(i);
        g.category_[cell] = a ? a->histogram.material() : kUnknownLabel;
        if (any_surface && a != nullptr && a->surface_count > 0)
          g.surface_[cell] = a->surface_offset;
      } else {
        g.state_[cell] = kFree;
      }
    });
  });
  return g;
}

std::vector<std::uint8_t> OccupancyGrid::outside() const {
  // The padding shell is outside by construction; the fill starts from its inner neighbours,
  // so that it never steps onto the shell and needs no bounds checks.
  std::vector<std::uint8_t> reached(state_.size(), 0);
  std::vector<std::uint32_t> stack;
  const int nx = dims_[0], ny = dims_[1], nz = dims_[2];
  std::vector<std::size_t> starts;
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) {
        const bool shell = x == 0 || y == 0 || z == 0 || x == nx - 1 || y == ny - 1 || z == nz - 1;
        if (!shell) {
          x = nx - 2;  // jump to the far side of this row
          continue;
        }
        reached[index(x, y, z)] = 1;
      }
  const auto passable = [&](std::size_t i) { return state_[i] != kOccupied; };
  for (int z = 1; z < nz - 1; ++z)
    for (int y = 1; y < ny - 1; ++y)
      for (int x = 1; x < nx - 1; ++x) {
        const bool inner_shell =
            x == 1 || y == 1 || z == 1 || x == nx - 2 || y == ny - 2 || z == nz - 2;
        if (!inner_shell) {
          x = nx - 3;
          continue;
        }
        floodFillFrom(index(x, y, z), reached, passable, stack);
      }
  return reached;
}

}  // namespace sonomap::acoustics
