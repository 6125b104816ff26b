#pragma once
// The native map file (.smap): little-endian binary, versioned, with CRC-32 checksums of the
// header and of the payload. Layout:
//   header : magic "SONOMAP\0", u32 version, u32 header bytes, f64 resolution_m, f64 prob_hit,
//            f64 prob_miss, f64 clamp_min, f64 clamp_max, f64 occupancy_threshold, u64 blocks,
//            u32 header CRC (of all header bytes before it)
//   blocks : sorted by key; i32 bx, by, bz; u64[8] observed mask; f32 log-odds per observed voxel;
//            u64[8] attribute mask; per attribute voxel u16 sum_r, sum_g, sum_b, u8 color_count,
//            u8[9] histogram, i8[3] surface offset (1/254 voxel), u8 surface count (version 2:
//            no surface fields, read as an unknown position, the voxel's centre; version 1: also
//            u32 sums, u16 count, u16[9] histogram, still read and narrowed: the same mean color
//            over at most 254 points, the histogram halved to fit)
//   trailer: u32 payload CRC (of the block bytes), magic "SMAPEND\0"

#include <filesystem>

#include "sonomap/core/error.hpp"
#include "sonomap/map/voxel_map.hpp"

namespace sonomap::map {

inline constexpr std::uint32_t kMapFileVersion = 3;  ///< written; versions 1 to 3 are read

/// Writes the map atomically (temporary file + rename); the output is byte-identical for equal
/// maps.
[[nodiscard]] Status saveMap(const VoxelMap& map, const std::filesystem::path& path);

/// Reads a map; truncated, corrupt or inconsistent files are rejected naming the file, the byte
/// offset and the problem.
[[nodiscard]] Expected<VoxelMap> loadMap(const std::filesystem::path& path);

/// The same on memory buffers (used by the file functions, by tests and by fuzzing).
[[nodiscard]] std::string serializeMap(const VoxelMap& map);
[[nodiscard]] Expected<VoxelMap> deserializeMap(std::string_view bytes, const std::string& what);

}  // namespace sonomap::map
