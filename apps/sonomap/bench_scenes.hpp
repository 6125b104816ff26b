#pragma once
// Synthetic scenes the benchmarks share.

#include "sonomap/map/voxel_map.hpp"

namespace sonomap::app {

/// A furnished 6.7 x 6.8 x 2.5 m room (a window, a door, a table, cabinets, a sofa, a TV), one
/// voxel thick shell, solid furniture, free interior: the scale of a scanned living room (and of
/// the demo's room).
[[nodiscard]] map::VoxelMap furnishedRoom(double res);

}  // namespace sonomap::app
