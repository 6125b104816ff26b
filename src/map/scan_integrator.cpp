#include "scan_integrator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include "dda_lanes.hpp"
#include "heap_bytes.hpp"
#include "sonomap/map/ray_traversal.hpp"

namespace sonomap::map {

void ScanScratch::reset(const VoxelKey& min_key, const VoxelKey& max_key) {
  clear();
  min_block_ = blockKeyOf(min_key);
  const VoxelKey max_block = blockKeyOf(max_key);
  dims_x_ = std::int64_t{max_block.x} - min_block_.x + 1;
  dims_y_ = std::int64_t{max_block.y} - min_block_.y + 1;
  dims_z_ = std::int64_t{max_block.z} - min_block_.z + 1;
  const double cells =
      static_cast<double>(dims_x_) * static_cast<double>(dims_y_) * static_cast<double>(dims_z_);
  dense_ = cells <= static_cast<double>(kMaxDenseBlocks);
  if (dense_) {
    const auto n = static_cast<std::size_t>(cells);
    if (dense_index_.size() < n) dense_index_.resize(n, -1);
  }
}

void ScanScratch::resetSparse() {
  clear();
  dense_ = false;
}

void ScanScratch::reindex(const VoxelKey& min_key, const VoxelKey& max_key) {
  if (dense_) return;
  const std::int32_t slots = static_cast<std::int32_t>(slot_keys_.size());
  // reset() would drop the slots: keep them, and index them over the box.
  std::vector<VoxelKey> keys;
  keys.swap(slot_keys_);
  std::vector<BlockMask> free;
  free.swap(free_);
  std::vector<BlockMask> hit;
  hit.swap(hit_);
  std::vector<std::int32_t> counter_index;
  counter_index.swap(counter_index_);
  std::vector<std::array<std::uint8_t, kBlockVoxels>> counters;
  counters.swap(counters_);
  reset(min_key, max_key);
  keys.swap(slot_keys_);
  free.swap(free_);
  hit.swap(hit_);
  counter_index.swap(counter_index_);
  counters.swap(counters_);
  if (!dense_) {
    for (std::int32_t s = 0; s < slots; ++s) sparse_index_.emplace(slot_keys_[s], s);
    return;
  }
  for (std::int32_t s = 0; s < slots; ++s) {
    const VoxelKey& b = slot_keys_[s];
    const std::int64_t i =
        ((std::int64_t{b.z} - min_block_.z) * dims_y_ + (b.y - min_block_.y)) * dims_x_ +
        (b.x - min_block_.x);
    dense_index_[static_cast<std::size_t>(i)] = s;
  }
}

void ScanScratch::clear() {
  if (dense_) {
    for (const VoxelKey& b : slot_keys_) {
      const std::int64_t i =
          ((std::int64_t{b.z} - min_block_.z) * dims_y_ + (b.y - min_block_.y)) * dims_x_ +
          (b.x - min_block_.x);
      dense_index_[static_cast<std::size_t>(i)] = -1;
    }
  }
  sparse_index_.clear();
  slot_keys_.clear();
  counter_index_.clear();
  counters_.clear();
  free_.clear();
  hit_.clear();
}

int ScanScratch::findSlot(const VoxelKey& b) const {
  if (dense_) {
    if (b.x < min_block_.x || b.y < min_block_.y || b.z < min_block_.z ||
        b.x - min_block_.x >= dims_x_ || b.y - min_block_.y >= dims_y_ ||
        b.z - min_block_.z >= dims_z_) {
      return -1;
    }
    const std::int64_t i =
        ((std::int64_t{b.z} - min_block_.z) * dims_y_ + (b.y - min_block_.y)) * dims_x_ +
        (b.x - min_block_.x);
    return dense_index_[static_cast<std::size_t>(i)];
  }
  const auto it = sparse_index_.find(b);
  return it == sparse_index_.end() ? -1 : it->second;
}

int ScanScratch::slotFor(const VoxelKey& b) {
  std::int32_t* entry;
  if (dense_) {
    const std::int64_t i =
        ((std::int64_t{b.z} - min_block_.z) * dims_y_ + (b.y - min_block_.y)) * dims_x_ +
        (b.x - min_block_.x);
    entry = &dense_index_[static_cast<std::size_t>(i)];
  } else {
    entry = &sparse_index_.try_emplace(b, -1).first->second;
  }
  if (*entry < 0) {
    *entry = static_cast<std::int32_t>(slot_keys_.size());
    slot_keys_.push_back(b);
    free_.emplace_back();
    hit_.emplace_back();
    counter_index_.push_back(-1);
  }
  return *entry;
}

std::uint8_t* ScanScratch::counters(int slot) {
  std::int32_t& index = counter_index_[static_cast<std::size_t>(slot)];
  if (index < 0) {
    index = static_cast<std::int32_t>(counters_.size());
    counters_.emplace_back();
    counters_.back().fill(0);
  }
  return counters_[static_cast<std::size_t>(index)].data();
}

std::size_t ScanScratch::heapBytes() const {
  return detail::heapBytes(dense_index_) + detail::heapBytes(sparse_index_) +
         detail::heapBytes(slot_keys_) + detail::heapBytes(free_) + detail::heapBytes(hit_) +
         detail::heapBytes(counter_index_) + detail::heapBytes(counters_);
}

std::size_t DenseFreeGrid::heapBytes() const { return detail::heapBytes(bits_); }

std::size_t ScanIntegrator::heapBytes() const {
  std::size_t bytes =
      detail::heapBytes(rays_) + detail::heapBytes(scratch_) + detail::heapBytes(grids_);
  for (const ScanScratch& s : scratch_) bytes += s.heapBytes();
  for (const DenseFreeGrid& g : grids_) bytes += g.heapBytes();
  return bytes;
}

bool DenseFreeGrid::reset(const VoxelKey& min_key, const VoxelKey& max_key,
                          std::size_t max_voxels) {
  // One voxel of margin: rounding can carry a walk one voxel past its segment's box.
  const VoxelKey lo = blockKeyOf({min_key.x - 1, min_key.y - 1, min_key.z - 1});
  const VoxelKey hi = blockKeyOf({max_key.x + 1, max_key.y + 1, max_key.z + 1});
  const std::int64_t nx = (std::int64_t{hi.x} - lo.x + 1) * kBlockSize;
  const std::int64_t ny = (std::int64_t{hi.y} - lo.y + 1) * kBlockSize;
  const std::int64_t nz = (std::int64_t{hi.z} - lo.z + 1) * kBlockSize;
  if (static_cast<double>(nx) * static_cast<double>(ny) * static_cast<double>(nz) >
      static_cast<double>(max_voxels)) {
    return false;
  }
  min_[0] = lo.x * kBlockSize;
  min_[1] = lo.y * kBlockSize;
  min_[2] = lo.z * kBlockSize;
  nx_ = nx;
  ny_ = ny;
  nz_ = nz;
  const auto words = static_cast<std::size_t>(nx * ny * nz / 64);
  bits_.assign(words, 0);
  return true;
}

void DenseFreeGrid::gatherInto(std::int64_t bx, std::int64_t by, std::int64_t bz,
                               BlockMask& mask) const {
  const auto* bytes = reinterpret_cast<const std::uint8_t*>(bits_.data());
  const std::int64_t row_bytes = nx_ / 8;
  for (int z = 0; z < kBlockSize; ++z) {
    std::uint64_t word = 0;
    const std::int64_t plane = (bz * kBlockSize + z) * ny_;
    for (int y = 0; y < kBlockSize; ++y) {
      const std::int64_t byte = (plane + by * kBlockSize + y) * row_bytes + bx;
      word |= std::uint64_t{bytes[byte]} << (8 * y);
    }
    mask.words[z] |= word;
  }
}

namespace {

// pointToKey with a truncating conversion and a correction instead of std::floor (SSE2 has no
// rounding instruction); equal to coordToKey for every finite coordinate in key range.
[[nodiscard]] inline std::int32_t fastCoordToKey(double c, double inv_resolution) {
  const double v = inv_resolution * c;
  const auto t = static_cast<std::int64_t>(v);
  return static_cast<std::int32_t>(t - (v < static_cast<double>(t) ? 1 : 0));
}
[[nodiscard]] inline VoxelKey fastKey(const Eigen::Vector3f& p, double inv_resolution) {
  return {fastCoordToKey(static_cast<double>(p.x()), inv_resolution),
          fastCoordToKey(static_cast<double>(p.y()), inv_resolution),
          fastCoordToKey(static_cast<double>(p.z()), inv_resolution)};
}

// hasVoxelKey and fastKey with one multiplication per coordinate (the same products).
[[nodiscard]] inline bool checkedFastKey(const Eigen::Vector3f& p, double inv_resolution,
                                         VoxelKey& key) {
  constexpr double kMaxKey = 1073741760.0;  // hasVoxelKey's bound
  const double x = static_cast<double>(p.x()) * inv_resolution;
  const double y = static_cast<double>(p.y()) * inv_resolution;
  const double z = static_cast<double>(p.z()) * inv_resolution;
  if (!(std::abs(x) < kMaxKey && std::abs(y) < kMaxKey && std::abs(z) < kMaxKey)) return false;
  const auto floorKey = [](double v) {
    const auto t = static_cast<std::int64_t>(v);
    return static_cast<std::int32_t>(t - (v < static_cast<double>(t) ? 1 : 0));
  };
  key = {floorKey(x), floorKey(y), floorKey(z)};
  return true;
}

// Capacity kept between scans; grows by half again so that scans of slowly growing size do
// not reallocate (and page-fault) every time.
template <typename T>
void reserveAtLeast(std::vector<T>& v, std::size_t n) {
  if (v.capacity() < n) v.reserve(n + n / 2);
}

// Dense path: four rays stepped together (dda_lanes.hpp); a step costs one add to a linear
// index and one OR, with no branch on the axis.
void traverseRaysDense(std::span<const RayEnd> rays, const Eigen::Vector3f& origin,
                       double resolution, double inv_resolution, DenseFreeGrid& grid) {
  const std::int64_t stride[3] = {grid.stride(0), grid.stride(1), grid.stride(2)};
  const VoxelKey origin_key = pointToKey(origin, inv_resolution);
  const std::int32_t origin_k[3] = {origin_key.x, origin_key.y, origin_key.z};
  const std::int64_t origin_index = grid.linearIndex(origin_k);
  std::size_t next_ray = 0;
  bool any = false;
  auto next = [&](detail::LaneRay& lane) {
    while (next_ray < rays.size()) {
      const RayEnd& ray = rays[next_ray++];
      RayDda dda;
      if (!dda.init(origin, ray.end, origin_key, ray.key, resolution)) continue;
      any = true;
      for (int i = 0; i < 3; ++i) {
        lane.t_max[i] = dda.t_max[i];
        lane.t_delta[i] = dda.t_delta[i];
        lane.delta[i] = dda.step[i] * stride[i];
      }
      lane.length = dda.length;
      lane.index = origin_index;
      lane.target = grid.linearIndex(dda.target);
      return true;
    }
    return false;
  };
  std::uint64_t* bits = grid.words();
  detail::walkLanes(next, [bits](std::int64_t i) {
    bits[static_cast<std::size_t>(i >> 6)] |= std::uint64_t{1} << (i & 63);
  });
  if (any) grid.set(origin_index);  // the first voxel of every ray
}

// Sets the free bits of the voxels rays cross, caching the current block's slot since
// consecutive voxels of a ray mostly share a block.
void traverseRays(std::span<const RayEnd> rays, const Eigen::Vector3f& origin, double resolution,
                  double inv_resolution, ScanScratch& scratch) {
  VoxelKey cached_block{std::numeric_limits<std::int32_t>::min(), 0, 0};
  BlockMask* cached_mask = nullptr;
  for (const RayEnd& ray : rays) {
    traverseRay(origin, ray.end, resolution, inv_resolution, [&](const VoxelKey& key) {
      const VoxelKey block = blockKeyOf(key);
      if (block != cached_block) {
        cached_block = block;
        cached_mask = &scratch.freeMask(scratch.slotFor(block));
      }
      cached_mask->set(localIndexOf(key));
    });
  }
}

}  // namespace

ScanStats ScanIntegrator::integrate(VoxelMap& map, const Eigen::Vector3f& origin_W,
                                    const PointCloud& cloud_W, const IntegrationOptions& options) {
  ScanStats stats;
  stats.points = cloud_W.size();
  const double resolution = map.options_.resolution_m;
  const double inv_resolution = map.inv_resolution_;
  const bool limited = options.max_range_m > 0.0;
  if (!hasVoxelKey(origin_W, inv_resolution)) {
    stats.skipped_nonfinite = cloud_W.size();
    return stats;
  }

  const std::size_t n = cloud_W.size();
  const Eigen::Vector3f* points = cloud_W.points.data();
  const bool has_colors = cloud_W.colors.size() == n;
  const bool has_categories = cloud_W.categories.size() == n;
  const bool has_weights = has_categories && cloud_W.label_weights.size() == n;
  const bool keep_hits = has_colors || has_categories;
  const bool octants = options.ray_subsampling == RaySubsampling::kPerEndpointOctant;
  const bool per_voxel = options.ray_subsampling == RaySubsampling::kPerEndpointVoxel;
  // Color and material of the endpoint voxels, point by point in cloud order, during the same
  // sweep (a list of hit points for a later pass was twice the cloud's memory traffic).
  // Neighbouring points mostly share a voxel: its attributes are looked up once per run. The
  // attributes layer is independent of the log-odds that pass 4 updates.
  VoxelKey attr_block_key{std::numeric_limits<std::int32_t>::min(), 0, 0};
  VoxelKey attr_key{};
  VoxelBlock* attr_block = nullptr;
  VoxelAttributes* attributes = nullptr;
  // The surface points of the current run of points in one voxel, summed relative to its centre
  // (voxel units): one running-mean update per run, not per point.
  const auto inv_resolution_f = static_cast<float>(inv_resolution);
  Eigen::Vector3f run_centre = Eigen::Vector3f::Zero(), run_sum = Eigen::Vector3f::Zero();
  int run_points = 0;
  auto flushSurface = [&] {
    if (run_points > 0)
      attributes->addSurfacePoints(run_sum.x(), run_sum.y(), run_sum.z(), run_points);
    run_sum.setZero();
    run_points = 0;
  };
  auto addAttributes = [&](std::size_t i, const VoxelKey& key) {
    if (attributes == nullptr || key != attr_key) {
      flushSurface();  // before attributesFor, which may move the run's attributes
      run_centre = Eigen::Vector3f(static_cast<float>(key.x), static_cast<float>(key.y),
                                   static_cast<float>(key.z)) +
                   Eigen::Vector3f::Constant(0.5f);
      const VoxelKey block_key = blockKeyOf(key);
      if (block_key != attr_block_key) {
        attr_block_key = block_key;
        attr_block = &map.blockAt(block_key);
      }
      // Valid until the next attributesFor on this block (which may insert).
      attributes = &attr_block->attributesFor(localIndexOf(key));
      attr_key = key;
    }
    run_sum += points[i] * inv_resolution_f - run_centre;
    ++run_points;
    if (has_colors) attributes->addColor(cloud_W.colors[i]);
    if (has_categories) {
      attributes->histogram.add(cloud_W.categories[i],
                                has_weights ? cloud_W.label_weights[i] : std::uint8_t{1});
    }
  };
  const int threads = std::clamp(options.threads, 1, 64);
  if (scratch_.size() < static_cast<std::size_t>(threads)) scratch_.resize(threads);
  ScanScratch& primary = scratch_[0];
  rays_.clear();
  VoxelKey min_key{};
  VoxelKey max_key{};

  // Per-voxel mode (OctoMap's computeDiscreteUpdate) in a single sweep over the cloud: the
  // cloud is read once (its first, cache-cold read was a third of the time), slots are found
  // in a hash map until the bounds are known, then indexed over the box like pass 1 would.
  auto sweepPerVoxel = [&]() -> bool {
    primary.resetSparse();
    const bool bounded = limited && options.max_range_m * inv_resolution < 1e9;
    VoxelKey reach_min{}, reach_max{};
    if (bounded) {
      const VoxelKey lo = pointToKey(
          Eigen::Vector3d(origin_W.cast<double>().array() - options.max_range_m), inv_resolution);
      const VoxelKey hi = pointToKey(
          Eigen::Vector3d(origin_W.cast<double>().array() + options.max_range_m), inv_resolution);
      reach_min = {lo.x - 1, lo.y - 1, lo.z - 1};
      reach_max = {hi.x + 1, hi.y + 1, hi.z + 1};
    }
    min_key = max_key = pointToKey(origin_W, inv_resolution);
    auto grow = [&](const VoxelKey& k) {
      min_key = {std::min(min_key.x, k.x), std::min(min_key.y, k.y), std::min(min_key.z, k.z)};
      max_key = {std::max(max_key.x, k.x), std::max(max_key.y, k.y), std::max(max_key.z, k.z)};
    };
    auto centreOf = [&](const VoxelKey& k) {  // OctoMap's keyToCoord, as a float point
      return Eigen::Vector3f(static_cast<float>(keyToCoord(k.x, resolution)),
                             static_cast<float>(keyToCoord(k.y, resolution)),
                             static_cast<float>(keyToCoord(k.z, resolution)));
    };
    // Each endpoint voxel's state, in its slot's counters.
    constexpr std::uint8_t kUnseen = 0, kHit = 1, kBeyondRange = 2;
    VoxelKey cached_block{std::numeric_limits<std::int32_t>::min(), 0, 0};
    BlockMask* hit_mask = nullptr;
    std::uint8_t* state_of = nullptr;
    VoxelKey last_far_key{std::numeric_limits<std::int32_t>::min(), 0, 0};
    std::size_t finite = 0;
    VoxelKey run_key{std::numeric_limits<std::int32_t>::min(), 0, 0};  // last hit voxel
    for (std::size_t i = 0; i < n; ++i) {
      // The sweep is bound by the cloud's cold read.
      if (i + 64 < n) __builtin_prefetch(points + i + 64);
      const Eigen::Vector3f& p = points[i];
      // The key of the point as given (before any range test), one ray to the key's centre;
      // the range test and the truncation use that centre, so a voxel is a hit for all of its
      // points or for none.
      VoxelKey key;
      if (!checkedFastKey(p, inv_resolution, key)) continue;
      ++finite;
      if (key == run_key) {  // neighbouring points mostly share a voxel: already a hit
        if (keep_hits) addAttributes(i, key);
        continue;
      }
      if (bounded && (key.x < reach_min.x || key.y < reach_min.y || key.z < reach_min.z ||
                      key.x > reach_max.x || key.y > reach_max.y || key.z > reach_max.z)) {
        // Outside the max-range cube, so its centre is beyond range too: no slot. A repeated
        // ray (same centre, same voxels) changes nothing; skipping the repeats of consecutive
        // points is only a saving.
        ++stats.beyond_max_range;
        if (key == last_far_key) continue;
        last_far_key = key;
        const Eigen::Vector3f end = truncateRay(origin_W, centreOf(key), options.max_range_m);
        rays_.push_back({end, fastKey(end, inv_resolution)});
        grow(rays_.back().key);
        continue;
      }
      const VoxelKey block = blockKeyOf(key);
      if (block != cached_block) {
        cached_block = block;
        const int slot = primary.slotFor(block);
        hit_mask = &primary.hitMask(slot);
        state_of = primary.counters(slot);
      }
      const int local = localIndexOf(key);
      std::uint8_t& state = state_of[local];
      if (state == kUnseen) {
        Eigen::Vector3f end = centreOf(key);
        const bool beyond = limited && rayLength(origin_W, end) > options.max_range_m;
        if (beyond) end = truncateRay(origin_W, end, options.max_range_m);
        state = beyond ? kBeyondRange : kHit;
        // The end's own key, as computeRayKeys takes it (equal to `key` for the centre wherever
        // float resolves half a voxel, i.e. |key| < 2^23).
        rays_.push_back({end, fastKey(end, inv_resolution)});
        grow(key);
        grow(rays_.back().key);
      }
      if (state == kBeyondRange) {
        ++stats.beyond_max_range;
        continue;
      }
      hit_mask->set(local);
      run_key = key;
      if (keep_hits) addAttributes(i, key);
    }
    stats.skipped_nonfinite = n - finite;
    if (finite == 0) {
      primary.clear();
      return false;
    }
    primary.reindex(min_key, max_key);
    for (int t = 1; t < threads; ++t) scratch_[t].reset(min_key, max_key);
    return true;
  };
  if (per_voxel) {
    if (!sweepPerVoxel()) return stats;
  } else {
    // Pass 1: the key bounds of everything a ray can touch: the finite points and the origin,
    // clipped to the max-range cube around the origin (truncated ends lie inside both).
    Eigen::Vector3f lo = origin_W;
    Eigen::Vector3f hi = origin_W;
    std::size_t finite = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3f& p = points[i];
      if (!hasVoxelKey(p, inv_resolution)) continue;
      ++finite;
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    stats.skipped_nonfinite = n - finite;
    if (finite == 0) return stats;
    min_key = pointToKey(lo, inv_resolution);
    max_key = pointToKey(hi, inv_resolution);
    // (A max range beyond the key range limits nothing the box does not already.)
    if (limited && options.max_range_m * inv_resolution < 1e9) {
      const VoxelKey reach_lo = pointToKey(
          Eigen::Vector3d(origin_W.cast<double>().array() - options.max_range_m), inv_resolution);
      const VoxelKey reach_hi = pointToKey(
          Eigen::Vector3d(origin_W.cast<double>().array() + options.max_range_m), inv_resolution);
      // One voxel of slack on each side for the float rounding of truncated ends.
      min_key = {std::max(min_key.x, reach_lo.x) - 1, std::max(min_key.y, reach_lo.y) - 1,
                 std::max(min_key.z, reach_lo.z) - 1};
      max_key = {std::min(max_key.x, reach_hi.x) + 1, std::min(max_key.y, reach_hi.y) + 1,
                 std::min(max_key.z, reach_hi.z) + 1};
    }

    for (int t = 0; t < threads; ++t) scratch_[t].reset(min_key, max_key);
    reserveAtLeast(rays_, finite);

    // Pass 2, one sweep in cloud order: endpoint voxels into the hit masks, ray ends, and the
    // optional ray subsampling, stratified: each endpoint voxel is split into 2x2x2 cells and the
    // first ray (in cloud order) ending in each cell is kept, so the kept rays of a voxel spread
    // over the bundle of rays that end in it.
    {
      const double inv_half = 2.0 * inv_resolution;
      VoxelKey cached_block{std::numeric_limits<std::int32_t>::min(), 0, 0};
      int slot = -1;
      BlockMask* hit_mask = nullptr;
      std::uint8_t* taken = nullptr;
      for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3f& p = points[i];
        if (!hasVoxelKey(p, inv_resolution)) continue;
        Eigen::Vector3f end = p;
        const bool beyond = limited && rayLength(origin_W, p) > options.max_range_m;
        if (beyond) {
          end = truncateRay(origin_W, p, options.max_range_m);
          ++stats.beyond_max_range;
        }
        // The key at half the voxel size gives the octant; floor(2x) >> 1 == floor(x) exactly
        // (scaling by 2 is exact in binary floating point).
        VoxelKey key;
        int octant = 0;
        if (octants) {
          const VoxelKey half = fastKey(end, inv_half);
          key = {half.x >> 1, half.y >> 1, half.z >> 1};
          octant = (half.x & 1) | ((half.y & 1) << 1) | ((half.z & 1) << 2);
        } else {
          key = fastKey(end, inv_resolution);
        }
        const VoxelKey block = blockKeyOf(key);
        if (block != cached_block) {
          cached_block = block;
          slot = primary.slotFor(block);
          hit_mask = &primary.hitMask(slot);
          taken = nullptr;
        }
        const int local = localIndexOf(key);
        if (!beyond) {
          hit_mask->set(local);
          if (keep_hits) addAttributes(i, key);
        }
        if (octants) {
          if (taken == nullptr) taken = primary.counters(slot);
          std::uint8_t& bits = taken[local];
          const auto bit = static_cast<std::uint8_t>(1u << octant);
          if ((bits & bit) != 0) continue;
          bits = static_cast<std::uint8_t>(bits | bit);
        }
        rays_.push_back({end, key});
      }
    }
  }  // pass 1 and 2
  if (keep_hits) flushSurface();

  // Pass 3: free space along every ray, split over threads with private scratch.
  const std::span<const RayEnd> all_rays(rays_);
  if (grids_.size() < static_cast<std::size_t>(threads)) grids_.resize(threads);
  bool dense = true;
  for (int t = 0; t < threads && dense; ++t)
    dense = grids_[t].reset(min_key, max_key, options.dense_grid_max_voxels);
  auto traverse = [&](std::span<const RayEnd> rays, int t) {
    if (dense) {
      traverseRaysDense(rays, origin_W, resolution, inv_resolution, grids_[t]);
    } else {
      traverseRays(rays, origin_W, resolution, inv_resolution, scratch_[t]);
    }
  };
  if (threads == 1) {
    traverse(all_rays, 0);
  } else {
    std::vector<std::jthread> workers;
    const std::size_t chunk = (all_rays.size() + threads - 1) / threads;
    for (int t = 1; t < threads; ++t) {
      const std::size_t begin = std::min(all_rays.size(), t * chunk);
      const std::size_t count = std::min(chunk, all_rays.size() - begin);
      workers.emplace_back([&, t, begin, count] { traverse(all_rays.subspan(begin, count), t); });
    }
    traverse(all_rays.subspan(0, std::min(chunk, all_rays.size())), 0);
    workers.clear();  // joins
    if (!dense) {
      for (int t = 1; t < threads; ++t) {
        ScanScratch& other = scratch_[t];
        for (std::size_t s = 0; s < other.slotCount(); ++s) {
          BlockMask& into = primary.freeMask(primary.slotFor(other.slotKey(static_cast<int>(s))));
          const BlockMask& from = other.freeMask(static_cast<int>(s));
          for (int w = 0; w < kBlockWords; ++w) into.words[w] |= from.words[w];
        }
      }
    }
  }

  // Pass 4: one update per voxel; endpoints win over free space.
  const OccupancyLogOdds& model = map.model_;
  // One merge pass over the block's compact log-odds array: existing values are updated in
  // place, newly observed voxels are inserted in rank order.
  std::vector<float> merged;
  auto apply = [&](const VoxelKey& block_key, BlockMask& free, const BlockMask* hit) {
    VoxelBlock& block = map.blockAt(block_key);
    BlockMask next = block.observed;
    for (int w = 0; w < kBlockWords; ++w) {
      if (hit != nullptr) free.words[w] &= ~hit->words[w];
      next.words[w] |= free.words[w] | (hit != nullptr ? hit->words[w] : 0);
    }
    const bool grows = next.words != block.observed.words;
    merged.clear();
    std::size_t old_rank = 0;
    next.forEach([&](int i) {
      const bool known = block.observed.test(i);
      float value = known ? block.log_odds[old_rank++] : 0.0f;
      if (free.test(i)) {
        value = model.update(value, model.miss);
        ++stats.free_voxels;
      } else if (hit != nullptr && hit->test(i)) {
        value = model.update(value, model.hit);
        ++stats.hit_voxels;
      }
      merged.push_back(value);
    });
    if (grows) {
      block.log_odds.assign(merged.begin(), merged.end());  // exact capacity
      block.observed = next;
    } else {
      std::copy(merged.begin(), merged.end(), block.log_odds.begin());
    }
  };
  if (dense) {
    const DenseFreeGrid& first = grids_[0];
    const VoxelKey b0 = first.firstBlock();
    for (std::int64_t bz = 0; bz < first.blocksZ(); ++bz)
      for (std::int64_t by = 0; by < first.blocksY(); ++by)
        for (std::int64_t bx = 0; bx < first.blocksX(); ++bx) {
          const VoxelKey block_key{b0.x + static_cast<std::int32_t>(bx),
                                   b0.y + static_cast<std::int32_t>(by),
                                   b0.z + static_cast<std::int32_t>(bz)};
          BlockMask free;
          for (int t = 0; t < threads; ++t) grids_[t].gatherInto(bx, by, bz, free);
          const int slot = primary.findSlot(block_key);
          if (slot < 0 && !free.any()) continue;
          apply(block_key, free, slot < 0 ? nullptr : &primary.hitMask(slot));
        }
  } else {
    for (std::size_t s = 0; s < primary.slotCount(); ++s) {
      const int slot = static_cast<int>(s);
      apply(primary.slotKey(slot), primary.freeMask(slot), &primary.hitMask(slot));
    }
  }

  for (int t = 0; t < threads; ++t) scratch_[t].clear();
  return stats;
}

}  // namespace sonomap::map
