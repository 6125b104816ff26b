#include "material_options.hpp"

#include "sonomap/core/atomic_file.hpp"

namespace sonomap::app {

void addMaterialOptions(CLI::App& sub, MaterialArgs& args) {
  sub.add_option("--materials", args.materials,
                 "Material database JSON (default: data/materials/materials.json)");
  sub.add_option("--assignment", args.assignment,
                 "Category -> material JSON (default: data/materials/category_materials.json)");
}

std::filesystem::path materialsPath(const MaterialArgs& args) {
  return args.materials.empty() ? acoustics::defaultMaterialsPath()
                                : std::filesystem::path(args.materials);
}
std::filesystem::path assignmentPath(const MaterialArgs& args) {
  return args.assignment.empty() ? acoustics::defaultAssignmentPath()
                                 : std::filesystem::path(args.assignment);
}

std::vector<PathArgument> materialInputs(const MaterialArgs& args) {
  return {{"--materials", materialsPath(args)}, {"--assignment", assignmentPath(args)}};
}

std::pair<acoustics::MaterialDatabase, acoustics::MaterialAssignment> loadMaterials(
    const MaterialArgs& args) {
  // A FIFO would block the JSON reader and /dev/zero feed it forever.
  orFail(checkRegularFileForReading(materialsPath(args)));
  orFail(checkRegularFileForReading(assignmentPath(args)));
  auto db = orFail(args.materials.empty() ? acoustics::MaterialDatabase::loadDefault()
                                          : acoustics::MaterialDatabase::load(args.materials));
  auto assignment = orFail(acoustics::MaterialAssignment::load(assignmentPath(args), db));
  return {std::move(db), std::move(assignment)};
}

void checkAssignmentCovers(const MaterialArgs& args, const acoustics::MaterialDatabase& db,
                           const acoustics::MaterialAssignment& assignment,
                           const std::array<bool, kNumCategories>& used, const std::string& user) {
  orFail(assignment.checkUsedCategories(db, used, assignmentPath(args).string(),
                                        materialsPath(args).string(), user));
}

std::array<bool, kNumCategories> mapCategories(const map::VoxelMap& m) {
  std::array<bool, kNumCategories> used{};
  m.forEachOccupied([&](const map::VoxelView& v) {
    if (v.material() < kNumCategories) used[v.material()] = true;
  });
  return used;
}

}  // namespace sonomap::app
