#pragma once
// A dense copy of a VoxelMap's occupancy over its bounds (plus one voxel of padding), for the
// neighbourhood-heavy analyses (surfaces, flood fills, meshing): one byte per voxel instead of a
// hash lookup per neighbour.

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "sonomap/core/category.hpp"
#include "sonomap/core/error.hpp"
#include "sonomap/map/voxel_map.hpp"

namespace sonomap::acoustics {

/// The 6 face directions, in the order of the exposure bits: -x, +x, -y, +y, -z, +z.
inline constexpr std::array<std::array<int, 3>, 6> kFaceDirections = {
    {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}}};

struct OccupancyGridOptions {
  /// Refuse maps whose bounding box needs more voxels than this (memory: 2 bytes per voxel, 5
  /// when the map has surface positions).
  std::size_t max_voxels = 600'000'000;
};

class OccupancyGrid {
 public:
  enum State : std::uint8_t { kUnknown = 0, kFree = 1, kOccupied = 2 };

  /// Copies `map` (every observed voxel) into a dense grid. Errors: empty map, too large.
  [[nodiscard]] static Expected<OccupancyGrid> build(const map::VoxelMap& map,
                                                     const OccupancyGridOptions& options = {});

  [[nodiscard]] int nx() const { return dims_[0]; }
  [[nodiscard]] int ny() const { return dims_[1]; }
  [[nodiscard]] int nz() const { return dims_[2]; }
  [[nodiscard]] std::size_t size() const { return state_.size(); }
  [[nodiscard]] double resolution_m() const { return resolution_m_; }
  /// Key of grid cell (0, 0, 0).
  [[nodiscard]] const map::VoxelKey& origin() const { return origin_; }

  [[nodiscard]] std::size_t index(int x, int y, int z) const {
    return static_cast<std::size_t>(x) +
           static_cast<std::size_t>(dims_[0]) *
               (static_cast<std::size_t>(y) +
                static_cast<std::size_t>(dims_[1]) * static_cast<std::size_t>(z));
  }
  /// Signed index offset of a neighbour step.
  [[nodiscard]] std::ptrdiff_t stride(int dx, int dy, int dz) const {
    return dx + static_cast<std::ptrdiff_t>(dims_[0]) *
                    (dy + static_cast<std::ptrdiff_t>(dims_[1]) * dz);
  }
  [[nodiscard]] bool inside(int x, int y, int z) const {
    return x >= 0 && y >= 0 && z >= 0 && x < dims_[0] && y < dims_[1] && z < dims_[2];
  }
  [[nodiscard]] std::array<int, 3> cellOf(std::size_t i) const {
    const auto nx = static_cast<std::size_t>(dims_[0]);
    const auto ny = static_cast<std::size_t>(dims_[1]);
    return {static_cast<int>(i % nx), static_cast<int>((i / nx) % ny),
            static_cast<int>(i / (nx * ny))};
  }
  [[nodiscard]] map::VoxelKey keyOf(std::size_t i) const {
    const auto c = cellOf(i);
    return {origin_.x + c[0], origin_.y + c[1], origin_.z + c[2]};
  }
  /// Cell of a key; false if outside the grid.
  [[nodiscard]] bool cellOfKey(const map::VoxelKey& k, std::size_t& i) const {
    const int x = k.x - origin_.x, y = k.y - origin_.y, z = k.z - origin_.z;
    if (!inside(x, y, z)) return false;
    i = index(x, y, z);
    return true;
  }

  [[nodiscard]] State state(std::size_t i) const { return static_cast<State>(state_[i]); }
  [[nodiscard]] bool occupied(std::size_t i) const { return state_[i] == kOccupied; }
  [[nodiscard]] bool free(std::size_t i) const { return state_[i] == kFree; }
  /// Category id (histogram arg-max) of an occupied voxel; 255 unknown.
  [[nodiscard]] std::uint8_t category(std::size_t i) const { return category_[i]; }
  [[nodiscard]] const std::vector<std::uint8_t>& states() const { return state_; }
  /// Where the surface lies in occupied cell i along `axis`, relative to the cell's centre, in
  /// voxels (-1/2..1/2; VoxelAttributes::surfaceOffset); 0 where the map does not know it.
  [[nodiscard]] double surfaceOffset(std::size_t i, int axis) const {
    return surface_.empty()
               ? 0.0
               : surface_[i][axis] / static_cast<double>(map::VoxelAttributes::kSurfaceSteps);
  }
  /// Overwrites one cell (the room envelope closes a scan in a copy), with an unknown surface
  /// position. Keep the padding shell non-occupied: the flood fills rely on it.
  void set(std::size_t i, State state, std::uint8_t category = kUnknownLabel) {
    state_[i] = state;
    category_[i] = state == kOccupied ? category : kUnknownLabel;
    if (!surface_.empty()) surface_[i] = {};
  }

  /// Grows `reached` (0/1 per cell) from `seed` through cells with passable(i), 6-connected
  /// (depth-first, explicit stack). Precondition: passable is false on the padding shell, and the
  /// seed is not on it, so every neighbour index is valid.
  template <typename Passable>
  void floodFillFrom(std::size_t seed, std::vector<std::uint8_t>& reached, Passable&& passable,
                     std::vector<std::uint32_t>& stack) const {
    if (reached[seed] || !passable(seed)) return;
    const std::ptrdiff_t strides[6] = {
        -1, 1, -stride(0, 1, 0), stride(0, 1, 0), -stride(0, 0, 1), stride(0, 0, 1)};
    reached[seed] = 1;
    stack.assign(1, static_cast<std::uint32_t>(seed));
    while (!stack.empty()) {
      const std::size_t i = stack.back();
      stack.pop_back();
      for (const std::ptrdiff_t d : strides) {
        const auto j = static_cast<std::size_t>(static_cast<std::ptrdiff_t>(i) + d);
        if (!reached[j] && passable(j)) {
          reached[j] = 1;
          stack.push_back(static_cast<std::uint32_t>(j));
        }
      }
    }
  }
  /// The cells connected to the outside of the map's bounds through non-occupied cells
  /// (6-connected); the padding shell included.
  [[nodiscard]] std::vector<std::uint8_t> outside() const;
  /// True for a cell of the padding shell.
  [[nodiscard]] bool onShell(std::size_t i) const {
    const auto c = cellOf(i);
    return c[0] == 0 || c[1] == 0 || c[2] == 0 || c[0] == dims_[0] - 1 || c[1] == dims_[1] - 1 ||
           c[2] == dims_[2] - 1;
  }

 private:
  std::array<int, 3> dims_{};
  map::VoxelKey origin_;
  double resolution_m_ = 0.0;
  std::vector<std::uint8_t> state_;
  std::vector<std::uint8_t> category_;
  /// Per cell, VoxelAttributes::surface_offset (zero if unknown); empty if no cell has one.
  std::vector<std::array<std::int8_t, 3>> surface_;
};

}  // namespace sonomap::acoustics
