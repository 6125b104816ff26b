#pragma once
// Integer voxel keys. Key k covers [k * res, (k + 1) * res) on each axis; the conversion follows
// OctoMap's coordToKey/keyToCoord (floor in double precision) so keys compare 1:1 with OctoMap's
// (OctoMap key = sonomap key + 32768).

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>

#include <Eigen/Core>

namespace sonomap::map {

struct VoxelKey {
  std::int32_t x = 0;
  std::int32_t y = 0;
  std::int32_t z = 0;
  friend bool operator==(const VoxelKey&, const VoxelKey&) = default;
  friend auto operator<=>(const VoxelKey&, const VoxelKey&) = default;
};

struct VoxelKeyHash {
  std::size_t operator()(const VoxelKey& k) const noexcept {
    // Large primes (Teschner et al. 2003) spread neighbouring keys over the table.
    return static_cast<std::size_t>(static_cast<std::uint32_t>(k.x) * 73856093u ^
                                    static_cast<std::uint32_t>(k.y) * 19349669u ^
                                    static_cast<std::uint32_t>(k.z) * 83492791u);
  }
};

/// Key of the voxel containing coordinate `c` (metres), given 1 / resolution.
[[nodiscard]] inline std::int32_t coordToKey(double c, double inv_resolution) {
  return static_cast<std::int32_t>(std::floor(inv_resolution * c));
}
[[nodiscard]] inline VoxelKey pointToKey(const Eigen::Vector3d& p, double inv_resolution) {
  return {coordToKey(p.x(), inv_resolution), coordToKey(p.y(), inv_resolution),
          coordToKey(p.z(), inv_resolution)};
}
[[nodiscard]] inline VoxelKey pointToKey(const Eigen::Vector3f& p, double inv_resolution) {
  return pointToKey(Eigen::Vector3d(p.cast<double>()), inv_resolution);
}
/// True if `p` is finite and its keys stay inside int32 even at half the voxel size (octant keys),
/// with slack for the one-voxel margins of a scan's key box. Other points have no voxel key
/// (converting them would be undefined behaviour): the map skips them like non-finite ones.
[[nodiscard]] inline bool hasVoxelKey(const Eigen::Vector3f& p, double inv_resolution) {
  constexpr double kMaxKey = 1073741760.0;  // 2^30 - 64
  const auto ok = [&](float c) {
    return std::abs(static_cast<double>(c) * inv_resolution) < kMaxKey;
  };
  return ok(p.x()) && ok(p.y()) && ok(p.z());  // false for NaN and inf
}

/// Center coordinate of key `k` (metres).
[[nodiscard]] inline double keyToCoord(std::int32_t k, double resolution) {
  return (static_cast<double>(k) + 0.5) * resolution;
}
[[nodiscard]] inline Eigen::Vector3d keyToCenter(const VoxelKey& k, double resolution) {
  return {keyToCoord(k.x, resolution), keyToCoord(k.y, resolution), keyToCoord(k.z, resolution)};
}

}  // namespace sonomap::map
