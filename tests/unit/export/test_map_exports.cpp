#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <octomap/ColorOcTree.h>
#include <unistd.h>

#include "sonomap/export/octomap_export.hpp"
#include "sonomap/export/ply_export.hpp"

namespace sonomap::exporting {
namespace {

class MapExports : public ::testing::Test {
 protected:
  void SetUp() override {
    // One folder per test and process: ctest -j runs the tests of this fixture side by side.
    dir_ = std::filesystem::temp_directory_path() /
           ("sonomap_export_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    PointCloud c;
    // A 1 m x 1 m wall at x = 2 m, one point per 5 cm cell, material "door" (4), red.
    for (int i = 0; i < 20; ++i)
      for (int j = 0; j < 20; ++j) {
        c.points.emplace_back(2.01f, -0.5f + 0.05f * i + 0.02f, 0.05f * j + 0.02f);
        c.colors.push_back({200, 10, 10});
        c.categories.push_back(4);
      }
    map_.integrateScan({0.0f, 0.0f, 0.5f}, c);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
  map::VoxelMap map_{map::MapOptions{0.05, {}}};
};

TEST_F(MapExports, AsciiPlyListsEveryOccupiedVoxel) {
  const auto path = dir_ / "m.ply";
  ASSERT_TRUE(exportPly(map_, path, {PlyEncoding::kAscii, false}).ok());
  std::ifstream in(path);
  std::string line;
  std::size_t vertices = 0;
  bool saw_door_comment = false;
  while (std::getline(in, line) && line != "end_header") {
    if (line.rfind("element vertex ", 0) == 0) vertices = std::stoul(line.substr(15));
    if (line == "comment material 4 door (wood panel)") saw_door_comment = true;
  }
  EXPECT_TRUE(saw_door_comment);
  EXPECT_EQ(vertices, map_.stats().occupied_voxels);
  EXPECT_EQ(vertices, 400u);
  std::size_t rows = 0;
  float x, y, z, confidence, log_odds;
  int r, g, b, material;
  while (in >> x >> y >> z >> r >> g >> b >> material >> confidence >> log_odds) {
    EXPECT_NEAR(x, 2.025f, 1e-5);
    EXPECT_EQ(r, 200);
    EXPECT_EQ(material, 4);
    EXPECT_FLOAT_EQ(confidence, 1.0f);
    EXPECT_FLOAT_EQ(log_odds, map_.model().hit);
    ++rows;
  }
  EXPECT_EQ(rows, vertices);
}

TEST_F(MapExports, BinaryPlyHasExactSize) {
  const auto path = dir_ / "m.ply";
  ASSERT_TRUE(exportPly(map_, path, {PlyEncoding::kBinaryLittleEndian, true}).ok());
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  const std::string bytes = s.str();
  const auto header_end = bytes.find("end_header\n");
  ASSERT_NE(header_end, std::string::npos);
  constexpr std::size_t kVertexBytes = 3 * 4 + 3 + 1 + 4 + 4;
  EXPECT_EQ(bytes.size() - header_end - 11, 400u * kVertexBytes);
  // Material coloring: first vertex color is the door palette color.
  const auto* first = reinterpret_cast<const std::uint8_t*>(bytes.data() + header_end + 11 + 12);
  EXPECT_EQ(first[0], kCategoryColors[4].r);
  EXPECT_EQ(first[1], kCategoryColors[4].g);
  EXPECT_EQ(first[3], 4);
}

TEST_F(MapExports, OctomapFileReadsBackWithSameOccupancyAndColors) {
  const auto path = dir_ / "m.ot";
  ASSERT_TRUE(exportOctomap(map_, path, {OctomapColoring::kRgb, true}).ok());
  std::unique_ptr<octomap::AbstractOcTree> read(octomap::AbstractOcTree::read(path.string()));
  ASSERT_NE(read, nullptr);
  auto* tree = dynamic_cast<octomap::ColorOcTree*>(read.get());
  ASSERT_NE(tree, nullptr);
  EXPECT_DOUBLE_EQ(tree->getResolution(), 0.05);
  std::size_t checked = 0;
  map_.forEachObserved([&](const map::VoxelView& v) {
    const Eigen::Vector3d c = map_.centerOf(v.key);
    const octomap::ColorOcTreeNode* node = tree->search(c.x(), c.y(), c.z());
    ASSERT_NE(node, nullptr);
    EXPECT_EQ(tree->isNodeOccupied(node), map_.model().occupied(v.log_odds));
    if (map_.model().occupied(v.log_odds)) {
      EXPECT_EQ(node->getColor().r, 200);
    }
    ++checked;
  });
  EXPECT_EQ(checked, map_.stats().observed_voxels);
}

TEST_F(MapExports, OutOfRangeKeysAndMissingDirectoriesAreErrors) {
  map::VoxelMap far(map::MapOptions{0.01, {}});
  far.setLogOdds({40000, 0, 0}, 1.0f);
  const Status s = exportOctomap(far, dir_ / "far.ot");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("key range"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "far.ot"));
  EXPECT_FALSE(exportPly(map_, dir_ / "missing" / "m.ply").ok());
}

}  // namespace
}  // namespace sonomap::exporting
