#pragma once
// Per-scan work of VoxelMap::integrateScan. Rays are traversed into scratch bit masks (one free
// and one hit mask per touched block) instead of hash sets of keys, so each voxel costs a bit
// test; the masks are then applied to the map once per voxel, which gives OctoMap's
// "each key updated once per scan, hits win over free" semantics exactly.

#include <array>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "sonomap/map/voxel_map.hpp"

namespace sonomap::map {

/// A ray to traverse: free space from the scan origin to `end` (exclusive of end's voxel).
struct RayEnd {
  Eigen::Vector3f end;
  VoxelKey key;  ///< key of `end`, computed once per scan
};

/// Scratch masks for the blocks one scan touches. Blocks inside the scan's bounding box are
/// found by direct indexing (dense index over the box); scans whose box is too large for that
/// fall back to a hash map.
class ScanScratch {
 public:
  /// Prepares for a scan whose voxels lie in [min_key, max_key].
  void reset(const VoxelKey& min_key, const VoxelKey& max_key);
  /// The slot of a block (created on first use).
  int slotFor(const VoxelKey& block_key);
  [[nodiscard]] int findSlot(const VoxelKey& block_key) const;

  [[nodiscard]] std::size_t slotCount() const { return slot_keys_.size(); }
  [[nodiscard]] const VoxelKey& slotKey(int slot) const { return slot_keys_[slot]; }
  BlockMask& freeMask(int slot) { return free_[slot]; }
  BlockMask& hitMask(int slot) { return hit_[slot]; }
  /// Per-voxel counters of a slot (rays cast per endpoint voxel), zeroed on first use.
  std::uint8_t* counters(int slot);
  /// Prepares for a scan whose bounds are not known yet: slots in a hash map.
  void resetSparse();
  /// After resetSparse(), once the bounds are known: indexes the slots so far over the box
  /// [min_key, max_key] (which must hold them all) as reset() would.
  void reindex(const VoxelKey& min_key, const VoxelKey& max_key);
  /// Releases the slots (keeps capacity).
  void clear();
  /// Heap bytes held (at capacity).
  [[nodiscard]] std::size_t heapBytes() const;

 private:
  static constexpr std::size_t kMaxDenseBlocks = std::size_t{1} << 24;  // 64 MiB of int32 index

  bool dense_ = false;
  VoxelKey min_block_{};
  std::int64_t dims_x_ = 0, dims_y_ = 0, dims_z_ = 0;
  std::vector<std::int32_t> dense_index_;  // -1 = no slot
  std::unordered_map<VoxelKey, std::int32_t, VoxelKeyHash> sparse_index_;
  std::vector<VoxelKey> slot_keys_;
  std::vector<BlockMask> free_;
  std::vector<BlockMask> hit_;
  std::vector<std::int32_t> counter_index_;  // per slot: index into counters_, -1 none
  std::vector<std::array<std::uint8_t, kBlockVoxels>> counters_;
};

/// Free-space bits of a scan in a dense grid over its bounding box (x fastest; the box is
/// aligned to blocks so each 8-voxel row of a block is one byte). Rays then mark voxels through a
/// linear index that the DDA updates with one add per step, with no block lookups.
class DenseFreeGrid {
 public:
  /// Covers [min_key, max_key] (grown to whole blocks); false if that exceeds max_voxels.
  bool reset(const VoxelKey& min_key, const VoxelKey& max_key, std::size_t max_voxels);
  [[nodiscard]] std::int64_t linearIndex(const std::int32_t key[3]) const {
    return ((std::int64_t{key[2]} - min_[2]) * ny_ + (key[1] - min_[1])) * nx_ + (key[0] - min_[0]);
  }
  /// Index increments of one step along each axis.
  [[nodiscard]] std::int64_t stride(int axis) const {
    return axis == 0 ? 1 : (axis == 1 ? nx_ : nx_ * ny_);
  }
  [[nodiscard]] std::uint64_t* words() { return bits_.data(); }
  void set(std::int64_t i) {
    bits_[static_cast<std::size_t>(i >> 6)] |= std::uint64_t{1} << (i & 63);
  }
  /// ORs the bits of block (bx, by, bz) (block coordinates relative to the grid) into `mask`.
  void gatherInto(std::int64_t bx, std::int64_t by, std::int64_t bz, BlockMask& mask) const;
  [[nodiscard]] std::int64_t blocksX() const { return nx_ / kBlockSize; }
  [[nodiscard]] std::int64_t blocksY() const { return ny_ / kBlockSize; }
  [[nodiscard]] std::int64_t blocksZ() const { return nz_ / kBlockSize; }
  /// Block key of the grid's first block.
  [[nodiscard]] VoxelKey firstBlock() const {
    return {min_[0] >> kBlockBits, min_[1] >> kBlockBits, min_[2] >> kBlockBits};
  }
  [[nodiscard]] std::size_t heapBytes() const;

 private:
  std::int32_t min_[3] = {0, 0, 0};
  std::int64_t nx_ = 0, ny_ = 0, nz_ = 0;
  std::vector<std::uint64_t> bits_;
};

class ScanIntegrator {
 public:
  ScanStats integrate(VoxelMap& map, const Eigen::Vector3f& origin_W, const PointCloud& cloud_W,
                      const IntegrationOptions& options);
  /// Heap bytes of the buffers kept between scans.
  [[nodiscard]] std::size_t heapBytes() const;

 private:
  std::vector<RayEnd> rays_;
  std::vector<ScanScratch> scratch_;  // one per thread; [0] also holds the hits
  std::vector<DenseFreeGrid> grids_;  // one per thread, for scans whose box is small enough
};

}  // namespace sonomap::map
