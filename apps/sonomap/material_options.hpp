#pragma once
// The --materials / --assignment options the acoustic commands share, and loading them.

#include <array>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "command.hpp"
#include "sonomap/acoustics/material_database.hpp"
#include "sonomap/map/voxel_map.hpp"

namespace sonomap::app {

struct MaterialArgs {
  std::string materials;   // database file; empty: the project's
  std::string assignment;  // category -> material file; empty: the project's
};

void addMaterialOptions(CLI::App& sub, MaterialArgs& args);
[[nodiscard]] std::filesystem::path materialsPath(const MaterialArgs& args);
[[nodiscard]] std::filesystem::path assignmentPath(const MaterialArgs& args);
/// The material files as inputs that no output may overwrite.
[[nodiscard]] std::vector<PathArgument> materialInputs(const MaterialArgs& args);
/// Loads the database and the assignment (fails the command with a message naming the file).
[[nodiscard]] std::pair<acoustics::MaterialDatabase, acoustics::MaterialAssignment> loadMaterials(
    const MaterialArgs& args);

/// The one check of the assignment against the database, for every command: the categories
/// `user` (the map or mesh file) has must have a material in the database. A partial
/// --assignment with your own --materials leaves the others at the paper's materials.
void checkAssignmentCovers(const MaterialArgs& args, const acoustics::MaterialDatabase& db,
                           const acoustics::MaterialAssignment& assignment,
                           const std::array<bool, kNumCategories>& used, const std::string& user);
/// The categories of a map's occupied voxels.
[[nodiscard]] std::array<bool, kNumCategories> mapCategories(const map::VoxelMap& m);

}  // namespace sonomap::app
