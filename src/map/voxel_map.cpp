#include "sonomap/map/voxel_map.hpp"

#include <cmath>
#include <limits>

#include "heap_bytes.hpp"
#include "scan_integrator.hpp"
#include "sonomap/map/ray_traversal.hpp"

namespace sonomap::map {

Status MapOptions::validate() const {
  if (!std::isfinite(resolution_m) || resolution_m < 0.001 || resolution_m > 10.0) {
    return makeError("map: resolution {} m is outside [0.001, 10] m", resolution_m);
  }
  return occupancy.validate();
}

VoxelMap::VoxelMap(const MapOptions& options)
    : options_(options),
      model_(options.occupancy),
      inv_resolution_(1.0 / options.resolution_m),
      integrator_(std::make_unique<ScanIntegrator>()) {}

VoxelMap::~VoxelMap() = default;
VoxelMap::VoxelMap(VoxelMap&&) noexcept = default;
VoxelMap& VoxelMap::operator=(VoxelMap&&) noexcept = default;

VoxelMap VoxelMap::copy() const {
  VoxelMap out(options_);
  out.model_ = model_;
  out.blocks_.reserve(blocks_.size());
  out.block_list_.reserve(block_list_.size());
  for (const auto& [key, block] : block_list_) {
    auto& slot = out.blocks_[key];
    slot = std::make_unique<VoxelBlock>(*block);
    out.block_list_.emplace_back(key, slot.get());
  }
  return out;
}

ScanStats VoxelMap::integrateScan(const Eigen::Vector3f& origin_W, const PointCloud& cloud_W,
                                  const IntegrationOptions& options) {
  return integrator_->integrate(*this, origin_W, cloud_W, options);
}

const VoxelBlock* VoxelMap::findBlock(const VoxelKey& block_key) const {
  const auto it = blocks_.find(block_key);
  return it == blocks_.end() ? nullptr : it->second.get();
}

VoxelBlock& VoxelMap::blockAt(const VoxelKey& block_key) {
  auto& slot = blocks_[block_key];
  if (!slot) {
    slot = std::make_unique<VoxelBlock>();
    block_list_.emplace_back(block_key, slot.get());
  }
  return *slot;
}

Occupancy VoxelMap::occupancyAt(const VoxelKey& key) const {
  const VoxelBlock* block = findBlock(blockKeyOf(key));
  const int i = localIndexOf(key);
  if (block == nullptr || !block->observed.test(i)) return Occupancy::kUnknown;
  return model_.occupied(block->logOdds(i)) ? Occupancy::kOccupied : Occupancy::kFree;
}

Occupancy VoxelMap::occupancyAt(const Eigen::Vector3d& p_W) const {
  return occupancyAt(keyOf(p_W));
}

std::optional<VoxelView> VoxelMap::voxel(const VoxelKey& key) const {
  const VoxelBlock* block = findBlock(blockKeyOf(key));
  const int i = localIndexOf(key);
  if (block == nullptr || !block->observed.test(i)) return std::nullopt;
  return VoxelView{key, block->logOdds(i), block->findAttributes(i)};
}

void VoxelMap::setLogOdds(const VoxelKey& key, float log_odds) {
  blockAt(blockKeyOf(key)).setLogOdds(localIndexOf(key), log_odds);
}

VoxelAttributes& VoxelMap::attributesFor(const VoxelKey& key) {
  VoxelBlock& block = blockAt(blockKeyOf(key));
  return block.attributesFor(localIndexOf(key));
}

void VoxelMap::addObservation(const VoxelKey& key, const Rgb8* color, std::uint8_t category) {
  VoxelAttributes& attributes = attributesFor(key);
  if (color != nullptr) attributes.addColor(*color);
  attributes.histogram.add(category);
}

std::size_t VoxelMap::addLabels(const Eigen::Vector3f& origin_W, const PointCloud& cloud_W,
                                double max_range_m) {
  if (cloud_W.categories.size() != cloud_W.points.size()) return 0;
  const bool has_weights = cloud_W.label_weights.size() == cloud_W.points.size();
  std::size_t added = 0;
  for (std::size_t i = 0; i < cloud_W.points.size(); ++i) {
    const std::uint8_t category = cloud_W.categories[i];
    const Eigen::Vector3f& p = cloud_W.points[i];
    if (!hasVoxelKey(p, inv_resolution_)) continue;  // integrateScan skipped it too
    // The same test integrateScan uses, so exactly its hit points get labels.
    if (max_range_m > 0.0 && rayLength(origin_W, p) > max_range_m) continue;
    const VoxelKey key = keyOf(p.cast<double>());
    if (occupancyAt(key) == Occupancy::kUnknown) continue;
    attributesFor(key).histogram.add(category, has_weights ? cloud_W.label_weights[i] : 1);
    ++added;
  }
  return added;
}

std::optional<MapBounds> VoxelMap::occupiedBounds() const {
  constexpr auto kMax = std::numeric_limits<std::int32_t>::max();
  constexpr auto kMin = std::numeric_limits<std::int32_t>::min();
  VoxelKey lo{kMax, kMax, kMax};
  VoxelKey hi{kMin, kMin, kMin};
  bool any = false;
  forEachOccupied([&](const VoxelView& v) {
    any = true;
    lo = {std::min(lo.x, v.key.x), std::min(lo.y, v.key.y), std::min(lo.z, v.key.z)};
    hi = {std::max(hi.x, v.key.x), std::max(hi.y, v.key.y), std::max(hi.z, v.key.z)};
  });
  if (!any) return std::nullopt;
  const double r = options_.resolution_m;
  MapBounds bounds;
  bounds.min_key = lo;
  bounds.max_key = hi;
  bounds.min_m = Eigen::Vector3d(lo.x, lo.y, lo.z) * r;
  bounds.max_m = Eigen::Vector3d(hi.x + 1.0, hi.y + 1.0, hi.z + 1.0) * r;
  return bounds;
}

std::size_t VoxelMap::memoryBytes() const {
  // Every layer counts: the log-odds array of each block is usually its largest allocation.
  std::size_t bytes =
      sizeof(VoxelMap) + detail::heapBytes(blocks_) + detail::heapBytes(block_list_);
  for (const auto& [key, block] : block_list_) {
    bytes += detail::heapBytes(sizeof(VoxelBlock)) + detail::heapBytes(block->log_odds) +
             detail::heapBytes(block->attributes);
  }
  return bytes;
}

std::size_t VoxelMap::scratchBytes() const {
  return detail::heapBytes(sizeof(ScanIntegrator)) + integrator_->heapBytes();
}

void VoxelMap::releaseScratch() { integrator_ = std::make_unique<ScanIntegrator>(); }

MapStats VoxelMap::stats() const {
  MapStats s;
  s.blocks = block_list_.size();
  for (const auto& [key, block] : block_list_) {
    s.attribute_voxels += static_cast<std::size_t>(block->has_attributes.count());
    // One packed value per observed voxel: a compare each, no walk over the bit mask.
    s.observed_voxels += block->log_odds.size();
    for (const float log_odds : block->log_odds) s.occupied_voxels += model_.occupied(log_odds);
  }
  s.free_voxels = s.observed_voxels - s.occupied_voxels;
  s.memory_bytes = memoryBytes();
  s.scratch_bytes = scratchBytes();
  return s;
}

void VoxelMap::clear() {
  blocks_.clear();
  block_list_.clear();
}

}  // namespace sonomap::map
