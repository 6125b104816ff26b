// Exports of degenerate maps (docs/reliability.md): an empty map (frames without valid depth)
// exports to every format without crashing.
#include <filesystem>

#include <gtest/gtest.h>
#include <octomap/ColorOcTree.h>

#include "sonomap/export/octomap_export.hpp"
#include "sonomap/export/ply_export.hpp"
#include "sonomap/map/voxel_map.hpp"

namespace sonomap::exporting {
namespace {

TEST(ExportEdgeCases, EmptyMapExportsToOctomap) {
  const auto dir = std::filesystem::temp_directory_path() / "sonomap_export_edge";
  std::filesystem::create_directories(dir);
  map::VoxelMap empty(map::MapOptions{0.05, {}});
  const auto path = dir / "empty.ot";
  const Status s = exportOctomap(empty, path, {});
  ASSERT_TRUE(s.ok()) << s.error().message;
  std::unique_ptr<octomap::AbstractOcTree> tree(octomap::AbstractOcTree::read(path.string()));
  ASSERT_NE(tree, nullptr);
  EXPECT_EQ(tree->size(), 0u);
  std::filesystem::remove_all(dir);
}

TEST(ExportEdgeCases, OctomapKeyRangeIsChecked) {
  // OctoMap keys are 16-bit: sonomap keys -32768..32767 fit, one voxel further does not, and
  // exportOctomap refuses exactly the maps fitsOctomapKeys rejects.
  const auto dir = std::filesystem::temp_directory_path() / "sonomap_export_key_range";
  std::filesystem::create_directories(dir);
  map::VoxelMap empty(map::MapOptions{0.05, {}});
  EXPECT_TRUE(fitsOctomapKeys(empty));
  for (const std::int32_t k : {-32769, -32768, 32767, 32768}) {
    map::VoxelMap m(map::MapOptions{0.05, {}});
    m.setLogOdds({0, 0, 0}, 1.0f);
    m.setLogOdds({0, k, 0}, 1.0f);
    const bool fits = k >= -32768 && k <= 32767;
    EXPECT_EQ(fitsOctomapKeys(m), fits) << k;
    const Status s = exportOctomap(m, dir / "m.ot", {});
    EXPECT_EQ(s.ok(), fits) << k;
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace sonomap::exporting
