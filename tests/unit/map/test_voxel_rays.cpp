// RaySubsampling::kPerEndpointVoxel must be OctoMap's insertPointCloud(..., discretize = true)
// voxel for voxel: liboctomap is the oracle, log-odds for log-odds, over several scans, with and
// without max range, 1 and 2 threads, dense grid and per-block scratch paths.

#include <random>
#include <tuple>

#include <gtest/gtest.h>

#include "sonomap/map/voxel_map.hpp"
#include "support/octomap_oracle.hpp"

namespace sonomap::map {
namespace {

// A camera-like scan: many points per endpoint voxel (a dense surface patch at 1-3 m) plus
// scattered points, so the deduplication of endpoint voxels matters.
PointCloud scanOf(std::mt19937& rng, const Eigen::Vector3f& origin) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  PointCloud cloud;
  for (int i = 0; i < 12000; ++i) {
    Eigen::Vector3f d(1.0f, 0.7f * u(rng), 0.5f * u(rng));
    const float range = i % 4 == 0 ? 0.4f + 2.6f * (0.5f + 0.5f * u(rng)) : 2.0f + 0.02f * u(rng);
    cloud.points.push_back(origin + range * d.normalized());
    cloud.colors.push_back({static_cast<std::uint8_t>(i % 251), 7, 9});
  }
  return cloud;
}

using Params = std::tuple<double, double, int, bool>;  // resolution, max range, threads, dense
class VoxelRaysLikeOctomapDiscretize : public ::testing::TestWithParam<Params> {};

TEST_P(VoxelRaysLikeOctomapDiscretize, LogOddsForLogOdds) {
  const auto [resolution, max_range, threads, dense] = GetParam();
  const MapOptions options{resolution, {}};
  VoxelMap ours(options);
  auto theirs = test::makeOcTree(options);
  IntegrationOptions io;
  io.ray_subsampling = RaySubsampling::kPerEndpointVoxel;
  io.max_range_m = max_range;
  io.threads = threads;
  if (!dense) io.dense_grid_max_voxels = 0;
  std::mt19937 rng(17);
  for (int scan = 0; scan < 3; ++scan) {
    const Eigen::Vector3f origin(0.013f + 0.31f * static_cast<float>(scan), -0.021f, 0.037f);
    const PointCloud cloud = scanOf(rng, origin);
    ours.integrateScan(origin, cloud, io);
    theirs->insertPointCloud(test::toOctomap(cloud), {origin.x(), origin.y(), origin.z()},
                             max_range, false, /*discretize=*/true);
    const auto a = test::sonomapVoxels(ours);
    const auto b = test::octomapVoxels(*theirs);
    ASSERT_EQ(a.size(), b.size()) << "scan " << scan;
    EXPECT_EQ(test::logOddsMismatches(ours, *theirs), 0u) << "scan " << scan;
  }
  EXPECT_GT(test::compareOccupied(ours, *theirs).theirs_occupied, 500u);
}

INSTANTIATE_TEST_SUITE_P(
    ResolutionsRangesThreads, VoxelRaysLikeOctomapDiscretize,
    ::testing::Values(std::make_tuple(0.05, -1.0, 1, true), std::make_tuple(0.02, -1.0, 2, true),
                      std::make_tuple(0.05, 1.5, 1, true), std::make_tuple(0.07, 2.0, 2, true),
                      std::make_tuple(0.05, -1.0, 1, false), std::make_tuple(0.07, 2.0, 2, false)));

// Only the free-space rays are subsampled: without a max range the hits, and so every point's
// color, are those of the exact mode.
TEST(VoxelRays, ColorsUseEveryPoint) {
  std::mt19937 rng(4);
  const Eigen::Vector3f origin(0.0f, 0.0f, 0.0f);
  const PointCloud cloud = scanOf(rng, origin);
  VoxelMap exact(MapOptions{0.05, {}});
  VoxelMap voxel(MapOptions{0.05, {}});
  exact.integrateScan(origin, cloud);
  IntegrationOptions io;
  io.ray_subsampling = RaySubsampling::kPerEndpointVoxel;
  voxel.integrateScan(origin, cloud, io);
  std::size_t compared = 0;
  exact.forEachOccupied([&](const VoxelView& v) {
    const auto w = voxel.voxel(v.key);
    ASSERT_TRUE(w.has_value());
    ASSERT_NE(w->attributes, nullptr);
    EXPECT_EQ(w->attributes->sum_r, v.attributes->sum_r);
    EXPECT_EQ(w->attributes->color_count, v.attributes->color_count);
    ++compared;
  });
  EXPECT_GT(compared, 500u);
  EXPECT_EQ(voxel.stats().occupied_voxels, compared);
}

// A point in range whose voxel centre is beyond it is no hit (and the reverse), as in OctoMap's
// discretize mode, where the range test sees the centre.
TEST(VoxelRays, MaxRangeTestsTheVoxelCentre) {
  VoxelMap m(MapOptions{0.1, {}});
  IntegrationOptions io;
  io.ray_subsampling = RaySubsampling::kPerEndpointVoxel;
  io.max_range_m = 0.5;
  PointCloud cloud;
  // Point 0.554 m away (beyond), its voxel centre (0.45, 0.05, 0.05) 0.495 m (in range).
  cloud.points.emplace_back(0.499f, 0.09f, 0.09f);
  cloud.points.emplace_back(0.0f, 0.49f, 0.0f);
  const Eigen::Vector3f origin(-0.04f, 0.0f, 0.0f);
  const auto stats = m.integrateScan(origin, cloud, io);
  EXPECT_EQ(stats.hit_voxels, 2u);
  EXPECT_EQ(stats.beyond_max_range, 0u);
  EXPECT_EQ(m.occupancyAt(VoxelKey{4, 0, 0}), Occupancy::kOccupied);
  VoxelMap far(MapOptions{0.1, {}});
  const Eigen::Vector3f far_origin(-0.06f, -0.06f, 0.0f);
  PointCloud one;
  one.points.emplace_back(0.43f, 0.0f, 0.0f);  // 0.494 m away, its voxel centre 0.524 m
  const auto far_stats = far.integrateScan(far_origin, one, io);
  EXPECT_EQ(far_stats.hit_voxels, 0u);
  EXPECT_EQ(far_stats.beyond_max_range, 1u);
  EXPECT_EQ(far.occupancyAt(VoxelKey{4, 0, 0}), Occupancy::kUnknown);
}

}  // namespace
}  // namespace sonomap::map
