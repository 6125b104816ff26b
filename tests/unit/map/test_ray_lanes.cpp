// The dense free-space pass steps four rays together (src/map/dda_lanes.hpp). These scans stress
// its lane bookkeeping: fewer rays than lanes, rays that end at once or visit nothing, rays
// along the axes (zero direction components), rays of very different lengths, every ray count
// modulo the lane count, and the octant mode's thread independence. OctoMap is the oracle.

#include <random>

#include <gtest/gtest.h>

#include "sonomap/map/voxel_map.hpp"
#include "support/octomap_oracle.hpp"

namespace sonomap::map {
namespace {

void expectLikeOctomap(const PointCloud& cloud, const Eigen::Vector3f& origin, double resolution,
                       double max_range, int threads) {
  MapOptions options{resolution, {}};
  VoxelMap ours(options);
  auto theirs = test::makeOcTree(options);
  IntegrationOptions io;
  io.max_range_m = max_range;
  io.threads = threads;
  ours.integrateScan(origin, cloud, io);
  theirs->insertPointCloud(test::toOctomap(cloud), {origin.x(), origin.y(), origin.z()}, max_range);
  EXPECT_EQ(test::logOddsMismatches(ours, *theirs), 0u)
      << cloud.size() << " points, resolution " << resolution << ", threads " << threads;
}

TEST(RayLanes, EveryRayCountUpToTwiceTheLanes) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (std::size_t n = 1; n <= 9; ++n) {
    PointCloud cloud;
    for (std::size_t i = 0; i < n; ++i)
      cloud.points.emplace_back(1.5f * u(rng), 1.5f * u(rng), 1.0f + u(rng));
    for (int threads : {1, 2}) expectLikeOctomap(cloud, {0.01f, 0.02f, 0.03f}, 0.02, -1.0, threads);
  }
}

TEST(RayLanes, AxisAlignedShortAndEmptyRays) {
  PointCloud cloud;
  const Eigen::Vector3f origin(0.105f, 0.205f, 0.305f);
  // Along each axis, both directions; inside the origin voxel (nothing to visit); one voxel
  // away; long diagonal rays mixed in so lanes end at very different times.
  for (int axis = 0; axis < 3; ++axis) {
    for (float sign : {-1.0f, 1.0f}) {
      Eigen::Vector3f p = origin;
      p[axis] += sign * 1.3f;
      cloud.points.push_back(p);
      p = origin;
      p[axis] += sign * 0.021f;
      cloud.points.push_back(p);
    }
  }
  cloud.points.push_back(origin + Eigen::Vector3f(0.001f, 0.001f, 0.0f));
  cloud.points.push_back(origin + Eigen::Vector3f(2.0f, -1.7f, 1.1f));
  cloud.points.push_back(origin + Eigen::Vector3f(1.0f, 1.0f, 0.0f));  // in the xy plane
  cloud.points.push_back(origin + Eigen::Vector3f(-0.5f, 0.0f, 0.5f));
  for (int threads : {1, 2}) {
    expectLikeOctomap(cloud, origin, 0.02, -1.0, threads);
    expectLikeOctomap(cloud, origin, 0.05, 0.8, threads);
  }
}

TEST(RayLanes, DenseCloudAtTwoCentimetres) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  PointCloud cloud;
  for (int i = 0; i < 3001; ++i) {
    const float r = 0.3f + 1.5f * (0.5f + 0.5f * u(rng));   // lengths from 0.3 to 1.8 m
    Eigen::Vector3f d(1.0f, 0.6f * u(rng), 0.5f * u(rng));  // a camera-like cone
    d.normalize();
    cloud.points.push_back(r * d);
  }
  for (int threads : {1, 2})
    expectLikeOctomap(cloud, {0.003f, -0.004f, 0.001f}, 0.02, 1.2, threads);
}

// Octant subsampling picks its rays in one sequential sweep, and the free bits of all threads
// are OR-ed, so the map does not depend on the thread count.
TEST(RayLanes, OctantModeIndependentOfThreads) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<PointCloud> clouds(2);
  for (auto& cloud : clouds)
    for (int i = 0; i < 8000; ++i)
      cloud.points.emplace_back(1.5f + 0.1f * u(rng), 0.8f * u(rng), 0.6f * u(rng));
  auto build = [&](int threads) {
    VoxelMap m(MapOptions{0.02, {}});
    IntegrationOptions io;
    io.threads = threads;
    io.ray_subsampling = RaySubsampling::kPerEndpointOctant;
    for (std::size_t s = 0; s < clouds.size(); ++s)
      m.integrateScan({0.1f * static_cast<float>(s), 0, 0}, clouds[s], io);
    return test::sonomapVoxels(m);
  };
  const auto one = build(1);
  EXPECT_GT(one.size(), 10000u);
  EXPECT_EQ(build(2), one);
  EXPECT_EQ(build(3), one);
}

// An endpoint voxel is never marked free in the scan that hits it, even when other rays of the
// octant mode cross it.
TEST(RayLanes, OctantModeNeverFreesAnEndpointVoxelOfTheSameScan) {
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  PointCloud cloud;
  for (int i = 0; i < 20000; ++i) {
    // Points spread through a volume, so many rays pass through other rays' endpoint voxels.
    cloud.points.emplace_back(1.0f + 1.0f * u(rng), 0.6f * u(rng), 0.6f * u(rng));
  }
  VoxelMap m(MapOptions{0.02, {}});
  IntegrationOptions io;
  io.ray_subsampling = RaySubsampling::kPerEndpointOctant;
  m.integrateScan({0, 0, 0}, cloud, io);
  for (const auto& p : cloud.points) {
    ASSERT_EQ(m.occupancyAt(Eigen::Vector3d(p.cast<double>())), Occupancy::kOccupied);
  }
}

// Max range: nothing beyond it is touched, and the truncated ends are not hits.
TEST(RayLanes, OctantModeRespectsMaxRange) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  PointCloud cloud;
  for (int i = 0; i < 20000; ++i) {
    Eigen::Vector3f d(u(rng), u(rng), u(rng));
    d.normalize();
    cloud.points.push_back((0.5f + 2.5f * (0.5f + 0.5f * u(rng))) * d);
  }
  VoxelMap m(MapOptions{0.02, {}});
  IntegrationOptions io;
  io.ray_subsampling = RaySubsampling::kPerEndpointOctant;
  io.max_range_m = 1.5;
  const auto stats = m.integrateScan({0, 0, 0}, cloud, io);
  EXPECT_GT(stats.beyond_max_range, 1000u);
  std::size_t occupied = 0;
  m.forEachObserved([&](const VoxelView& v) {
    // Voxel centres within range plus one voxel diagonal.
    EXPECT_LE(m.centerOf(v.key).norm(), 1.5 + 0.035) << v.key.x << " " << v.key.y << " " << v.key.z;
    if (m.model().occupied(v.log_odds)) ++occupied;
  });
  EXPECT_EQ(occupied, stats.hit_voxels);
  for (const auto& p : cloud.points) {
    if (p.norm() > 1.5f + 0.04f) {
      EXPECT_EQ(m.occupancyAt(Eigen::Vector3d(p.cast<double>())), Occupancy::kUnknown);
    }
  }
}

}  // namespace
}  // namespace sonomap::map
