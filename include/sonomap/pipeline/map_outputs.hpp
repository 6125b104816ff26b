#pragma once
// The files a mapping run writes into its folder once the map is done.

#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "sonomap/acoustics/room_acoustics.hpp"
#include "sonomap/core/error.hpp"
#include "sonomap/map/voxel_map.hpp"
#include "sonomap/pipeline/map_config.hpp"

namespace sonomap::pipeline {

/// What writeMapOutputs wrote and how long each took.
struct MapOutputs {
  std::vector<std::string> files;                       ///< file names inside the folder
  std::vector<std::pair<std::string, double>> seconds;  ///< per output
  std::optional<acoustics::RoomAcousticsReport> report;
  std::vector<std::string> warnings;  ///< outputs skipped, and why
};

/// Writes map.smap and, as `output` selects, map.ply + map_material.ply, map.ot +
/// map_material.ot, the surface mesh with materials (map.glb / .gltf / .obj), acoustics.json and
/// the map renders (map_color.png, map_material.png). Every file is written atomically.
/// `up_W`: the scene's up for the renders (the mean camera up of the run; +z for z-up worlds).
[[nodiscard]] Expected<MapOutputs> writeMapOutputs(
    const map::VoxelMap& map, const MapConfig::Output& output, const std::filesystem::path& dir,
    const Eigen::Vector3d& up_W = Eigen::Vector3d::UnitZ());

/// Every file a mapping run may write into its folder (writeMapOutputs, config.yaml, the frame
/// figures), for clearing an earlier run's outputs; "frames/frame_*.png" matches by prefix.
[[nodiscard]] std::vector<std::string> mapOutputNames();

/// The unit direction of a sum of camera up vectors; +z if it is (near) zero.
[[nodiscard]] Eigen::Vector3d sceneUp(const Eigen::Vector3d& camera_up_sum_W);

}  // namespace sonomap::pipeline
