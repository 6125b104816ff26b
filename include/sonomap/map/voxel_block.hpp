#pragma once
// Storage of one 8x8x8 block. Attributes live in separate layers, each packed in a dense array
// ranked by a bit mask: occupancy log-odds for every observed voxel (unobserved voxels cost one
// bit); color and material histogram only for voxels that were ever hit, so free space pays
// nothing for them.

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "sonomap/core/image.hpp"
#include "sonomap/map/material_histogram.hpp"

namespace sonomap::map {

inline constexpr int kBlockBits = 3;
inline constexpr int kBlockSize = 1 << kBlockBits;  // voxels per block edge
inline constexpr int kBlockVoxels = kBlockSize * kBlockSize * kBlockSize;
inline constexpr int kBlockWords = kBlockVoxels / 64;

/// Index of a voxel inside its block: x fastest.
[[nodiscard]] constexpr int localIndex(int lx, int ly, int lz) {
  return lx | (ly << kBlockBits) | (lz << (2 * kBlockBits));
}

/// 512-bit set over a block's voxels.
struct BlockMask {
  std::array<std::uint64_t, kBlockWords> words{};

  [[nodiscard]] bool test(int i) const { return (words[i >> 6] >> (i & 63)) & 1u; }
  void set(int i) { words[i >> 6] |= std::uint64_t{1} << (i & 63); }
  void reset(int i) { words[i >> 6] &= ~(std::uint64_t{1} << (i & 63)); }
  [[nodiscard]] int count() const {
    int n = 0;
    for (auto w : words) n += std::popcount(w);
    return n;
  }
  /// Number of set bits below bit i.
  [[nodiscard]] int rank(int i) const {
    int n = 0;
    for (int w = 0; w < (i >> 6); ++w) n += std::popcount(words[w]);
    const std::uint64_t below = (std::uint64_t{1} << (i & 63)) - 1;
    return n + std::popcount(words[i >> 6] & below);
  }
  [[nodiscard]] bool any() const {
    for (auto w : words)
      if (w) return true;
    return false;
  }
  /// Calls f(i) for each set bit i, ascending.
  template <typename F>
  void forEach(F&& f) const {
    for (int w = 0; w < kBlockWords; ++w) {
      std::uint64_t bits = words[w];
      while (bits) {
        f(w * 64 + std::countr_zero(bits));
        bits &= bits - 1;
      }
    }
  }
};

/// Color, material and surface position of a voxel that has been hit at least once: 20 bytes
/// (16 in map file version 2, 32 in version 1), the largest layer after the log-odds. The sums and
/// the count halve together when the count reaches 254 (even, so the mean is kept), so the color
/// is the exact mean of up to 254 points and then a mean that weights recent points more, as the
/// histogram's halving does for labels.
///
/// The surface position is where inside the voxel the surface lies (the mean of the points in it,
/// or of a mesh's area in it), relative to the voxel's centre. The volume and area of a room
/// depend on it: without it every surface sits in the middle of its voxel layer, up to half a
/// voxel from where it is.
struct VoxelAttributes {
  std::uint16_t sum_r = 0;  ///< sums of the point colors since the last halving (<= 255 x 254)
  std::uint16_t sum_g = 0;
  std::uint16_t sum_b = 0;
  std::uint8_t color_count = 0;  ///< points in the sums
  MaterialHistogram histogram;
  /// Surface position - voxel centre per axis, in steps of 1/kSurfaceSteps voxel (-127..127 is
  /// -1/2..1/2 voxel).
  std::array<std::int8_t, 3> surface_offset{};
  std::uint8_t surface_count = 0;  ///< points in that mean (halved like color_count); 0: unknown

  static constexpr std::uint8_t kMaxColorCount = 254;
  static constexpr float kSurfaceSteps = 254.0f;

  /// Adds one point color: the voxel color is the running mean of all of them.
  void addColor(const Rgb8& c) {
    if (color_count >= kMaxColorCount) {
      sum_r = static_cast<std::uint16_t>(sum_r >> 1);
      sum_g = static_cast<std::uint16_t>(sum_g >> 1);
      sum_b = static_cast<std::uint16_t>(sum_b >> 1);
      color_count = static_cast<std::uint8_t>(color_count >> 1);
    }
    sum_r = static_cast<std::uint16_t>(sum_r + c.r);
    sum_g = static_cast<std::uint16_t>(sum_g + c.g);
    sum_b = static_cast<std::uint16_t>(sum_b + c.b);
    ++color_count;
  }
  /// Rounded mean color; black before any color was added.
  [[nodiscard]] Rgb8 color() const {
    if (color_count == 0) return {};
    const std::uint32_t n = color_count;
    return {static_cast<std::uint8_t>((sum_r + n / 2) / n),
            static_cast<std::uint8_t>((sum_g + n / 2) / n),
            static_cast<std::uint8_t>((sum_b + n / 2) / n)};
  }
  /// Adds `count` surface points given by the sums of their offsets from the voxel's centre, in
  /// voxel units (each offset in [-1/2, 1/2]; the mean is clamped): the position is the running
  /// mean of all points, halved like the color's count (one update per run of points, as a scan
  /// delivers them, rather than one per point).
  void addSurfacePoints(float sum_dx_voxels, float sum_dy_voxels, float sum_dz_voxels, int count) {
    if (count <= 0) return;
    const int k = std::min<int>(count, kMaxColorCount);
    while (surface_count + k > kMaxColorCount)
      surface_count = static_cast<std::uint8_t>(surface_count >> 1);
    surface_count = static_cast<std::uint8_t>(surface_count + k);
    const float weight = static_cast<float>(k) / static_cast<float>(surface_count);
    const float inv_count = 1.0f / static_cast<float>(count);
    const float sum[3] = {sum_dx_voxels, sum_dy_voxels, sum_dz_voxels};
    for (int a = 0; a < 3; ++a) {
      const float old_steps = surface_offset[a];
      const float steps = std::clamp(sum[a] * inv_count, -0.5f, 0.5f) * kSurfaceSteps;
      const float mean = old_steps + (steps - old_steps) * weight;  // within +-127
      // Rounded half away from zero by truncation (lrint is a libm call here: a hot path).
      surface_offset[a] = static_cast<std::int8_t>(mean + (mean >= 0.0f ? 0.5f : -0.5f));
    }
  }
  /// One surface point, relative to the voxel's centre in voxel units.
  void addSurfacePoint(float dx_voxels, float dy_voxels, float dz_voxels) {
    addSurfacePoints(dx_voxels, dy_voxels, dz_voxels, 1);
  }
  /// Sets the position outright (a mesh's exact centroid), in voxel units as above.
  void setSurfaceOffset(double dx_voxels, double dy_voxels, double dz_voxels) {
    const double d[3] = {dx_voxels, dy_voxels, dz_voxels};
    for (int a = 0; a < 3; ++a) {
      surface_offset[a] = static_cast<std::int8_t>(
          std::lrint(std::clamp(d[a], -0.5, 0.5) * static_cast<double>(kSurfaceSteps)));
    }
    surface_count = 1;
  }
  /// Surface position - voxel centre along `axis`, in voxel units; 0 (the centre) when unknown.
  [[nodiscard]] double surfaceOffset(int axis) const {
    return surface_count == 0 ? 0.0 : surface_offset[axis] / static_cast<double>(kSurfaceSteps);
  }
};
static_assert(sizeof(VoxelAttributes) == 20, "attributes are packed in 20 bytes");

struct VoxelBlock {
  BlockMask observed;                       ///< voxels touched by any update
  std::vector<float> log_odds;              ///< one per observed voxel, ranked by `observed`
  BlockMask has_attributes;                 ///< voxels with an entry in `attributes`
  std::vector<VoxelAttributes> attributes;  ///< ranked by `has_attributes`

  /// Log-odds of observed voxel i.
  [[nodiscard]] float logOdds(int i) const {
    return log_odds[static_cast<std::size_t>(observed.rank(i))];
  }
  /// Sets voxel i's log-odds, marking it observed.
  void setLogOdds(int i, float value) {
    const auto r = static_cast<std::size_t>(observed.rank(i));
    if (!observed.test(i)) {
      observed.set(i);
      log_odds.insert(log_odds.begin() + static_cast<std::ptrdiff_t>(r), value);
    } else {
      log_odds[r] = value;
    }
  }
  /// Calls f(i, log_odds) for every observed voxel, ascending.
  template <typename F>
  void forEachObserved(F&& f) const {
    std::size_t j = 0;
    observed.forEach([&](int i) { f(i, log_odds[j++]); });
  }

  [[nodiscard]] const VoxelAttributes* findAttributes(int i) const {
    return has_attributes.test(i) ? &attributes[has_attributes.rank(i)] : nullptr;
  }
  /// The attributes of voxel i, created (zeroed) on first use.
  VoxelAttributes& attributesFor(int i) {
    const int r = has_attributes.rank(i);
    if (!has_attributes.test(i)) {
      has_attributes.set(i);
      attributes.insert(attributes.begin() + r, VoxelAttributes{});
    }
    return attributes[r];
  }
};

}  // namespace sonomap::map
