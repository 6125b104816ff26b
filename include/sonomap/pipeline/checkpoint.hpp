#pragma once
// Crash-safe checkpoints of a mapping run in its output folder: the map so far as
// checkpoint-<next frame>.smap, and checkpoint.yaml naming it with the position of the next frame,
// the dataset and the run's config. Each file is written atomically, the YAML last, and the map it
// replaces is removed only after the YAML points to the new one, so a process killed at any
// moment leaves a consistent checkpoint (or the previous one).

#include <cstddef>
#include <filesystem>
#include <string>

#include "sonomap/core/error.hpp"
#include "sonomap/map/voxel_map.hpp"

namespace sonomap::pipeline {

struct CheckpointInfo {
  std::size_t next_position = 0;  ///< first frame (position in the source) still to integrate
  std::string dataset;            ///< the dataset argument of the run
  std::string config_yaml;        ///< mapConfigToYaml of the run's config
  std::string map_file;           ///< file name of the map, beside checkpoint.yaml
};

inline constexpr const char* kCheckpointFile = "checkpoint.yaml";

/// Writes the map and then checkpoint.yaml into `dir`; removes the previous checkpoint's map.
[[nodiscard]] Status writeCheckpoint(const std::filesystem::path& dir, const map::VoxelMap& map,
                                     CheckpointInfo info);

/// Reads `dir`/checkpoint.yaml and the map it names. Errors name the file and the problem.
[[nodiscard]] Expected<std::pair<CheckpointInfo, map::VoxelMap>> readCheckpoint(
    const std::filesystem::path& dir);

/// Removes checkpoint.yaml and every checkpoint-*.smap in `dir` (after a finished run).
void removeCheckpoint(const std::filesystem::path& dir);

/// Removes temporary files that writeFileAtomically leaves when a process dies mid-write
/// (".<name>.tmp.<pid>.<n>") from `dir`, for processes that no longer run. Returns how many.
std::size_t removeStaleTemporaries(const std::filesystem::path& dir);

}  // namespace sonomap::pipeline
