#pragma once
// The occupancy map with color and material: block-sparse voxels (8^3 blocks in a hash map),
// OctoMap's insertPointCloud update semantics, a running-mean color and a material histogram
// for every voxel that was ever hit.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <unordered_map>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "sonomap/core/point_cloud.hpp"
#include "sonomap/map/occupancy_model.hpp"
#include "sonomap/map/voxel_block.hpp"
#include "sonomap/map/voxel_key.hpp"

namespace sonomap::map {

struct MapOptions {
  double resolution_m = 0.05;
  OccupancyOptions occupancy;

  /// Checks the resolution (finite, in [1 mm, 10 m]) and the occupancy model.
  [[nodiscard]] Status validate() const;
};

/// kNone: every point casts its ray (OctoMap's semantics, voxel for voxel).
/// kPerEndpointOctant: per endpoint voxel, only the first point (in cloud order) in each of its
/// 2x2x2 octants casts a ray. The kept rays are a subset of OctoMap's, so nothing is marked free
/// that OctoMap would not mark; a dense RGB-D cloud casts ~10x fewer rays at 5 cm.
/// kPerEndpointVoxel: OctoMap's insertPointCloud(..., discretize = true), voxel for voxel: one
/// ray per distinct endpoint voxel, cast to that voxel's centre; the max-range test and the
/// truncation use the centre too. Colors and labels still use every point whose voxel is a hit.
enum class RaySubsampling : std::uint8_t { kNone, kPerEndpointOctant, kPerEndpointVoxel };

/// Per-scan options of VoxelMap::integrateScan.
struct IntegrationOptions {
  /// Rays longer than this mark free space up to max_range_m and no hit; <= 0: unlimited.
  double max_range_m = -1.0;
  /// Threads for ray traversal (1 = the calling thread only).
  int threads = 1;
  /// Which points cast free-space rays (hits, colors and labels always use every point).
  RaySubsampling ray_subsampling = RaySubsampling::kNone;
  /// Scans whose bounding box holds at most this many voxels are traversed into a dense bit
  /// grid (fastest; 1 bit per voxel per thread); larger ones into per-block scratch masks.
  std::size_t dense_grid_max_voxels = std::size_t{1} << 28;
};

/// What one scan did.
struct ScanStats {
  std::size_t points = 0;             ///< points given
  std::size_t skipped_nonfinite = 0;  ///< NaN / inf points (or beyond the int32 key range), ignored
  std::size_t beyond_max_range = 0;   ///< points that only cleared free space
  std::size_t hit_voxels = 0;         ///< distinct voxels updated as occupied
  std::size_t free_voxels = 0;        ///< distinct voxels updated as free
};

enum class Occupancy : std::uint8_t { kUnknown, kFree, kOccupied };

/// A read-only view of one voxel.
struct VoxelView {
  VoxelKey key;
  float log_odds = 0.0f;
  const VoxelAttributes* attributes = nullptr;  ///< null for voxels never hit

  [[nodiscard]] Rgb8 color() const { return attributes ? attributes->color() : Rgb8{}; }
  [[nodiscard]] std::uint8_t material() const {
    return attributes ? attributes->histogram.material() : kUnknownLabel;
  }
  [[nodiscard]] float confidence() const {
    return attributes ? attributes->histogram.confidence() : 0.0f;
  }
};

struct MapBounds {
  VoxelKey min_key;                                 ///< inclusive
  VoxelKey max_key;                                 ///< inclusive
  Eigen::Vector3d min_m = Eigen::Vector3d::Zero();  ///< outer corner of min_key
  Eigen::Vector3d max_m = Eigen::Vector3d::Zero();  ///< outer corner of max_key
};

struct MapStats {
  std::size_t blocks = 0;
  std::size_t observed_voxels = 0;
  std::size_t occupied_voxels = 0;
  std::size_t free_voxels = 0;
  std::size_t attribute_voxels = 0;  ///< voxels with color / histogram
  std::size_t memory_bytes = 0;      ///< storage of the map (VoxelMap::memoryBytes)
  std::size_t scratch_bytes = 0;     ///< per-scan buffers kept between scans (scratchBytes)
};

class ScanIntegrator;  // src/map: per-scan scratch space, reused between scans

class VoxelMap {
 public:
  explicit VoxelMap(const MapOptions& options = {});
  ~VoxelMap();
  VoxelMap(VoxelMap&&) noexcept;
  VoxelMap& operator=(VoxelMap&&) noexcept;
  /// A deep copy of the stored map (not of the per-scan buffers). Explicit, as it costs as much
  /// memory as the map: e.g. a snapshot to publish while mapping goes on.
  [[nodiscard]] VoxelMap copy() const;

  [[nodiscard]] const MapOptions& options() const { return options_; }
  [[nodiscard]] double resolution_m() const { return options_.resolution_m; }
  [[nodiscard]] const OccupancyLogOdds& model() const { return model_; }

  /// Integrates one scan with OctoMap insertPointCloud semantics (discretize off; RaySubsampling
  /// gives the other ray modes): every ray from `origin_W` to a point marks the voxels it
  /// crosses free, except the endpoint voxel; each voxel is updated at most once per scan,
  /// endpoints win over free. Colors and categories (when present in `cloud_W`, with their
  /// label_weights) are integrated into the endpoint voxels, point by point. Non-finite points are
  /// skipped and counted.
  ScanStats integrateScan(const Eigen::Vector3f& origin_W, const PointCloud& cloud_W,
                          const IntegrationOptions& options = {});

  /// Occupancy of the voxel containing p_W.
  [[nodiscard]] Occupancy occupancyAt(const Eigen::Vector3d& p_W) const;
  [[nodiscard]] Occupancy occupancyAt(const VoxelKey& key) const;
  [[nodiscard]] std::optional<VoxelView> voxel(const VoxelKey& key) const;
  [[nodiscard]] VoxelKey keyOf(const Eigen::Vector3d& p_W) const {
    return pointToKey(p_W, inv_resolution_);
  }
  [[nodiscard]] Eigen::Vector3d centerOf(const VoxelKey& key) const {
    return keyToCenter(key, options_.resolution_m);
  }

  /// Direct edits, for map builders other than scans (mesh voxelization, file loading).
  void setLogOdds(const VoxelKey& key, float log_odds);
  /// Adds a color (optional) and a category label to a voxel's attributes (creating them).
  void addObservation(const VoxelKey& key, const Rgb8* color, std::uint8_t category);
  /// Adds the labels of a scan already integrated (its points, world frame) to the material
  /// histograms of their voxels, without touching occupancy or color: for labels that arrive
  /// after the geometry (real-time mode). The points integrateScan treated as hits get their
  /// label (unknown included, as there); non-finite points, points beyond `max_range_m` (> 0)
  /// from `origin_W` and voxels never observed are skipped. Returns the number of labels added.
  std::size_t addLabels(const Eigen::Vector3f& origin_W, const PointCloud& cloud_W,
                        double max_range_m = -1.0);
  /// Mutable attributes of a voxel (created on first use); the voxel must be observed.
  VoxelAttributes& attributesFor(const VoxelKey& key);

  /// Calls f(const VoxelView&) for every occupied voxel (log-odds >= threshold).
  template <typename F>
  void forEachOccupied(F&& f) const {
    forEachObserved([&](const VoxelView& v) {
      if (model_.occupied(v.log_odds)) f(v);
    });
  }
  /// Calls f(const VoxelView&) for every observed voxel, free ones included.
  template <typename F>
  void forEachObserved(F&& f) const {
    for (const auto& entry : blocks_) {
      // Named references, not a structured binding: clang 14 cannot capture bindings.
      const VoxelKey& block_key = entry.first;
      const VoxelBlock* block = entry.second.get();
      block->forEachObserved([&](int i, float log_odds) {
        const VoxelKey key{block_key.x * kBlockSize + (i & (kBlockSize - 1)),
                           block_key.y * kBlockSize + ((i >> kBlockBits) & (kBlockSize - 1)),
                           block_key.z * kBlockSize + (i >> (2 * kBlockBits))};
        f(VoxelView{key, log_odds, block->findAttributes(i)});
      });
    }
  }
  /// Calls f(block_key, const VoxelBlock&) for every block, in the order they were created. It
  /// walks a contiguous list rather than the hash table's nodes, which sit one per allocation
  /// between the blocks: on a 20 M-voxel map that took 18 ms for 47 k blocks, mostly TLB misses.
  template <typename F>
  void forEachBlock(F&& f) const {
    for (const auto& [block_key, block] : block_list_) f(block_key, *block);
  }
  /// Inserts or replaces a whole block (file loading).
  VoxelBlock& blockAt(const VoxelKey& block_key);

  /// Bounds of the occupied voxels; nullopt for a map without occupied voxels.
  [[nodiscard]] std::optional<MapBounds> occupiedBounds() const;
  [[nodiscard]] MapStats stats() const;
  /// Heap bytes of the stored map: hash table (buckets, nodes), blocks, and every layer
  /// (log-odds, attributes) at capacity, each allocation rounded as glibc's malloc does.
  [[nodiscard]] std::size_t memoryBytes() const;
  /// Heap bytes of the per-scan buffers integrateScan keeps between scans (ray list, bit grids,
  /// scratch masks); they scale with the largest scan, not with the map.
  [[nodiscard]] std::size_t scratchBytes() const;
  /// Frees those buffers (the next scan allocates them again).
  void releaseScratch();

  /// Removes everything (the options stay).
  void clear();

 private:
  friend class ScanIntegrator;
  using BlockTable = std::unordered_map<VoxelKey, std::unique_ptr<VoxelBlock>, VoxelKeyHash>;

  [[nodiscard]] const VoxelBlock* findBlock(const VoxelKey& block_key) const;

  MapOptions options_;
  OccupancyLogOdds model_;
  double inv_resolution_;
  BlockTable blocks_;
  /// Every block of blocks_ once, in creation order (blocks are removed only all at once).
  std::vector<std::pair<VoxelKey, VoxelBlock*>> block_list_;
  std::unique_ptr<ScanIntegrator> integrator_;
};

/// Block key of a voxel key (floor division by the block size).
[[nodiscard]] inline VoxelKey blockKeyOf(const VoxelKey& k) {
  return {k.x >> kBlockBits, k.y >> kBlockBits, k.z >> kBlockBits};
}
[[nodiscard]] inline int localIndexOf(const VoxelKey& k) {
  constexpr int m = kBlockSize - 1;
  return localIndex(k.x & m, k.y & m, k.z & m);
}

}  // namespace sonomap::map
