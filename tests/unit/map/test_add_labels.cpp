#include <gtest/gtest.h>

#include "sonomap/map/voxel_map.hpp"

namespace sonomap::map {
namespace {

PointCloud cloudOf(std::vector<Eigen::Vector3f> points, std::vector<std::uint8_t> categories) {
  PointCloud c;
  c.points = std::move(points);
  c.categories = std::move(categories);
  return c;
}

// Labels added after the geometry land in the same voxels, with the same counts, as labels
// integrated together with it; occupancy and color do not change.
TEST(AddLabels, EqualsLabelsIntegratedWithTheScan) {
  MapOptions o;
  o.resolution_m = 0.1;
  const Eigen::Vector3f origin(0.05f, 0.05f, 0.05f);
  const PointCloud labelled = cloudOf(
      {{1.03f, 0.02f, 0.01f}, {1.07f, 0.04f, 0.02f}, {0.02f, 1.51f, 0.03f}, {0.01f, 0.02f, 2.0f}},
      {0, 5, kUnknownLabel, 2});
  VoxelMap together(o);
  together.integrateScan(origin, labelled, {.max_range_m = 1.8});

  PointCloud geometry = labelled;
  geometry.categories.clear();
  VoxelMap later(o);
  later.integrateScan(origin, geometry, {.max_range_m = 1.8});
  for (const auto& k : {VoxelKey{10, 0, 0}, VoxelKey{0, 15, 0}}) {
    ASSERT_TRUE(later.voxel(k));
    EXPECT_EQ(later.voxel(k)->material(), kUnknownLabel);
  }
  // The point at 2 m is beyond max range: no hit, so no label (as in integrateScan).
  EXPECT_EQ(later.addLabels(origin, labelled, 1.8), 3u);
  for (const auto& k : {VoxelKey{10, 0, 0}, VoxelKey{0, 15, 0}}) {
    const auto a = together.voxel(k);
    const auto b = later.voxel(k);
    ASSERT_TRUE(a && b);
    EXPECT_EQ(a->log_odds, b->log_odds);
    for (int bin = 0; bin <= kNumCategories; ++bin) {
      EXPECT_EQ(a->attributes->histogram.count(bin), b->attributes->histogram.count(bin))
          << "voxel " << k.x << "," << k.y << " bin " << bin;
    }
  }
  EXPECT_EQ(later.voxel({10, 0, 0})->material(), 0u);  // tie 1:1 between wall and furniture
}

TEST(AddLabels, SkipsUnobservedVoxelsNonFinitePointsAndUnlabelledClouds) {
  VoxelMap m;
  const Eigen::Vector3f origin = Eigen::Vector3f::Zero();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(m.addLabels(origin, cloudOf({{1, 1, 1}, {nan, 0, 0}}, {3, 3})), 0u);
  EXPECT_EQ(m.stats().observed_voxels, 0u);  // nothing created
  EXPECT_EQ(m.addLabels(origin, cloudOf({{1, 1, 1}}, {})), 0u);
}

}  // namespace
}  // namespace sonomap::map
