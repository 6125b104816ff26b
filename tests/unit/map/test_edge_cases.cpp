// Numerical edge cases of the map (docs/reliability.md): poses far from the origin, very fine
// and very coarse resolutions, zero-length rays, points at the sensor origin, empty scans.
#include <cmath>
#include <limits>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "sonomap/map/map_file.hpp"
#include "sonomap/map/voxel_map.hpp"

namespace sonomap::map {
namespace {

PointCloud cloudOf(std::initializer_list<Eigen::Vector3f> points) {
  PointCloud c;
  for (const auto& p : points) c.points.push_back(p);
  return c;
}

/// Every observed voxel with its log-odds, keys shifted by -shift.
std::map<VoxelKey, float> voxelsOf(const VoxelMap& m, const VoxelKey& shift = {}) {
  std::map<VoxelKey, float> out;
  m.forEachObserved([&](const VoxelView& v) {
    out[{v.key.x - shift.x, v.key.y - shift.y, v.key.z - shift.z}] = v.log_odds;
  });
  return out;
}

/// A room-like scan around `origin`: rays in every direction to 1..4 m, with coordinates on a
/// 1/256 m grid (exact in float up to 2^15 m, so shifting by 1e4 m loses nothing).
PointCloud roomScan(const Eigen::Vector3d& origin, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0), range(1.0, 4.0);
  PointCloud c;
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d d(unit(rng), unit(rng), unit(rng));
    if (d.norm() < 1e-3) continue;
    const Eigen::Vector3d p = origin + d.normalized() * range(rng);
    const auto snap = [](double v) { return static_cast<float>(std::round(v * 256.0) / 256.0); };
    c.points.emplace_back(snap(p.x()), snap(p.y()), snap(p.z()));
  }
  return c;
}

PointCloud shifted(const PointCloud& c, const Eigen::Vector3f& by) {
  PointCloud out = c;
  for (auto& p : out.points) p += by;
  return out;
}

// At a dyadic resolution every ray computation is exact under the shift: the far map is the
// near map with its keys moved by shift / resolution, voxel for voxel, log-odds bit for bit.
TEST(MapEdgeCases, PoseFarFromTheOriginGivesTheSameVoxelsShifted) {
  for (const double resolution : {0.0625, 0.25}) {
    const Eigen::Vector3f origin(0.5f, 0.25f, 1.0f);
    const Eigen::Vector3f shift(10000.0f, -10000.0f, 10000.0f);
    const PointCloud near_cloud = roomScan(origin.cast<double>(), 3000, 7);
    VoxelMap near_map(MapOptions{resolution, {}});
    VoxelMap far_map(MapOptions{resolution, {}});
    for (int scan = 0; scan < 2; ++scan) {
      near_map.integrateScan(origin, near_cloud);
      far_map.integrateScan(origin + shift, shifted(near_cloud, shift));
    }
    const auto k = static_cast<std::int32_t>(10000.0 / resolution);
    const auto near_voxels = voxelsOf(near_map);
    const auto far_voxels = voxelsOf(far_map, {k, -k, k});
    EXPECT_GT(near_voxels.size(), 1000u);
    EXPECT_EQ(near_voxels, far_voxels) << "resolution " << resolution;
  }
}

// At 5 cm (not a binary fraction) the voxel borders are rounded differently 1e4 m away, so a ray
// grazing a voxel corner may take the other neighbour; occupied voxels (the endpoints) agree
// exactly and free voxels all but a few.
TEST(MapEdgeCases, PoseFarFromTheOriginAtFiveCentimetres) {
  const Eigen::Vector3f origin(0.5f, 0.25f, 1.0f);
  const Eigen::Vector3f shift(10000.0f, -10000.0f, 10000.0f);
  const PointCloud near_cloud = roomScan(origin.cast<double>(), 3000, 11);
  VoxelMap near_map(MapOptions{0.05, {}});
  VoxelMap far_map(MapOptions{0.05, {}});
  near_map.integrateScan(origin, near_cloud);
  far_map.integrateScan(origin + shift, shifted(near_cloud, shift));
  const auto near_voxels = voxelsOf(near_map);
  const auto far_voxels = voxelsOf(far_map, {200000, -200000, 200000});
  std::size_t same = 0, occupied_near = 0, occupied_same = 0;
  for (const auto& [key, lo] : near_voxels) {
    const auto it = far_voxels.find(key);
    const bool match = it != far_voxels.end() && it->second == lo;
    same += match;
    if (lo > 0) {
      ++occupied_near;
      occupied_same += match;
    }
  }
  EXPECT_EQ(occupied_same, occupied_near);
  EXPECT_GE(static_cast<double>(same) / near_voxels.size(), 0.995)
      << same << " of " << near_voxels.size();
  EXPECT_NEAR(static_cast<double>(far_voxels.size()), static_cast<double>(near_voxels.size()),
              0.005 * near_voxels.size());
}

TEST(MapEdgeCases, OneMillimetreResolution) {
  VoxelMap m(MapOptions{0.001, {}});
  // From the centre of voxel (0,0,0) along +x to the centre of voxel (1000,0,0).
  const auto stats =
      m.integrateScan({0.0005f, 0.0005f, 0.0005f}, cloudOf({{1.0005f, 0.0005f, 0.0005f}}));
  EXPECT_EQ(stats.hit_voxels, 1u);
  EXPECT_EQ(stats.free_voxels, 1000u);
  EXPECT_EQ(m.occupancyAt(VoxelKey{1000, 0, 0}), Occupancy::kOccupied);
  EXPECT_EQ(m.occupancyAt(VoxelKey{0, 0, 0}), Occupancy::kFree);
  EXPECT_EQ(m.occupancyAt(VoxelKey{999, 0, 0}), Occupancy::kFree);
  EXPECT_EQ(m.occupancyAt(VoxelKey{1001, 0, 0}), Occupancy::kUnknown);
  EXPECT_EQ(m.stats().observed_voxels, 1001u);
  // Round trip through the file keeps it.
  auto again = deserializeMap(serializeMap(m), "fine.smap");
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_EQ(voxelsOf(*again), voxelsOf(m));
}

TEST(MapEdgeCases, OneMetreAndTenMetreResolutions) {
  VoxelMap m(MapOptions{1.0, {}});
  const auto stats =
      m.integrateScan({0.5f, 0.5f, 0.5f}, cloudOf({{10.5f, 0.5f, 0.5f}, {0.5f, -3.5f, 0.5f}}));
  EXPECT_EQ(stats.hit_voxels, 2u);
  EXPECT_EQ(stats.free_voxels, 13u);  // keys 0..9 along x, 0..-3 along -y (0 shared)
  EXPECT_EQ(m.occupancyAt(Eigen::Vector3d(10.9, 0.1, 0.9)), Occupancy::kOccupied);
  EXPECT_EQ(m.occupancyAt(VoxelKey{0, -4, 0}), Occupancy::kOccupied);
  EXPECT_EQ(m.occupancyAt(VoxelKey{0, -1, 0}), Occupancy::kFree);

  VoxelMap coarse(MapOptions{10.0, {}});
  const auto coarse_stats =
      coarse.integrateScan({1.0f, 1.0f, 1.0f}, cloudOf({{3.0f, 2.0f, 1.0f}, {25.0f, 1.0f, 1.0f}}));
  EXPECT_EQ(coarse_stats.hit_voxels, 2u);   // the origin's own voxel and (2,0,0)
  EXPECT_EQ(coarse_stats.free_voxels, 1u);  // (1,0,0); (0,0,0) is a hit this scan
  EXPECT_EQ(coarse.occupancyAt(VoxelKey{0, 0, 0}), Occupancy::kOccupied);
  EXPECT_EQ(coarse.occupancyAt(VoxelKey{1, 0, 0}), Occupancy::kFree);
  EXPECT_EQ(coarse.occupancyAt(VoxelKey{2, 0, 0}), Occupancy::kOccupied);
}

TEST(MapEdgeCases, ResolutionsOutsideTheRangeAreRejected) {
  for (const double r : {0.0, 0.0009, 10.5, -0.05, std::numeric_limits<double>::infinity(),
                         std::numeric_limits<double>::quiet_NaN()}) {
    EXPECT_FALSE((MapOptions{r, {}}.validate().ok())) << r;
  }
  EXPECT_TRUE((MapOptions{0.001, {}}.validate().ok()));
  EXPECT_TRUE((MapOptions{10.0, {}}.validate().ok()));
}

// OctoMap: a ray whose end lies in the origin's voxel (zero length included) casts nothing; the
// endpoint is still a hit.
TEST(MapEdgeCases, PointAtTheSensorOriginIsAHitOnly) {
  VoxelMap m(MapOptions{0.05, {}});
  const Eigen::Vector3f origin(1.0f, 2.0f, 0.5f);
  const auto stats = m.integrateScan(origin, cloudOf({origin}));
  EXPECT_EQ(stats.points, 1u);
  EXPECT_EQ(stats.hit_voxels, 1u);
  EXPECT_EQ(stats.free_voxels, 0u);
  EXPECT_EQ(m.stats().observed_voxels, 1u);
  EXPECT_EQ(m.occupancyAt(origin.cast<double>()), Occupancy::kOccupied);
  EXPECT_FLOAT_EQ(m.voxel(m.keyOf(origin.cast<double>()))->log_odds, logOdds(0.7));
}

TEST(MapEdgeCases, ZeroLengthAndSameVoxelRaysCastNoFreeSpace) {
  for (const auto subsampling : {RaySubsampling::kNone, RaySubsampling::kPerEndpointOctant}) {
    for (const int threads : {1, 2}) {
      VoxelMap m(MapOptions{0.1, {}});
      IntegrationOptions options;
      options.ray_subsampling = subsampling;
      options.threads = threads;
      const Eigen::Vector3f origin(0.05f, 0.05f, 0.05f);
      PointCloud cloud;
      for (int i = 0; i < 1000; ++i) cloud.points.push_back(origin);        // zero length
      cloud.points.emplace_back(0.09f, 0.01f, 0.099f);                      // same voxel
      cloud.points.emplace_back(std::nextafter(0.1f, 0.0f), 0.05f, 0.05f);  // same voxel
      const auto stats = m.integrateScan(origin, cloud, options);
      EXPECT_EQ(stats.hit_voxels, 1u);
      EXPECT_EQ(stats.free_voxels, 0u);
      EXPECT_EQ(m.stats().observed_voxels, 1u);
      EXPECT_EQ(m.occupancyAt(VoxelKey{0, 0, 0}), Occupancy::kOccupied);
    }
  }
}

TEST(MapEdgeCases, MaxRangeWithAPointAtTheOrigin) {
  VoxelMap m(MapOptions{0.1, {}});
  IntegrationOptions options;
  options.max_range_m = 0.5;
  const Eigen::Vector3f origin(0.05f, 0.05f, 0.05f);
  const auto stats = m.integrateScan(origin, cloudOf({origin}), options);
  EXPECT_EQ(stats.beyond_max_range, 0u);
  EXPECT_EQ(stats.hit_voxels, 1u);
  EXPECT_EQ(stats.free_voxels, 0u);
}

TEST(MapEdgeCases, EmptyAndAllInvalidScansIntegrateNothing) {
  VoxelMap m(MapOptions{0.05, {}});
  const auto empty = m.integrateScan({0, 0, 0}, PointCloud{});
  EXPECT_EQ(empty.points, 0u);
  EXPECT_EQ(empty.hit_voxels, 0u);
  EXPECT_EQ(empty.free_voxels, 0u);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const auto invalid = m.integrateScan({0, 0, 0}, cloudOf({{nan, nan, nan}, {nan, 0, 0}}));
  EXPECT_EQ(invalid.points, 2u);
  EXPECT_EQ(invalid.skipped_nonfinite, 2u);
  EXPECT_EQ(invalid.hit_voxels, 0u);
  EXPECT_EQ(m.stats().observed_voxels, 0u);
  EXPECT_FALSE(m.occupiedBounds().has_value());
  // An empty map saves and loads.
  auto again = deserializeMap(serializeMap(m), "empty.smap");
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_EQ(again->stats().observed_voxels, 0u);
}

TEST(MapEdgeCases, PointsOnVoxelBordersAndNegativeCoordinates) {
  VoxelMap m(MapOptions{0.25, {}});
  // Exactly on a border: the voxel above (floor), as OctoMap; just below zero: key -1.
  EXPECT_EQ(m.keyOf({0.25, 0.0, -0.0}), (VoxelKey{1, 0, 0}));
  EXPECT_EQ(m.keyOf({-1e-12, -0.25, -0.2500001}), (VoxelKey{-1, -1, -2}));
  const auto stats = m.integrateScan({0.125f, 0.125f, 0.125f}, cloudOf({{-0.5f, 0.125f, 0.125f}}));
  EXPECT_EQ(stats.hit_voxels, 1u);
  EXPECT_EQ(stats.free_voxels, 2u);  // keys 0 and -1; -2 is the endpoint
  EXPECT_EQ(m.occupancyAt(VoxelKey{-2, 0, 0}), Occupancy::kOccupied);
}

// Points (or a sensor origin) so far away that their voxel key does not fit 32 bits. Today the
// float -> int32 conversion in coordToKey is undefined and, on x86, gives INT32_MIN, so the scan's
// key box spans 2^31 voxels and ScanScratch::reset throws std::length_error (an abort in the
// CLI). Expected: such points are skipped and counted like non-finite ones. Disabled until
// src/map/scan_integrator.cpp checks the range (docs/reliability.md, "Known gaps").
TEST(MapEdgeCases, PointsBeyondTheKeyRangeAreSkipped) {
  VoxelMap m(MapOptions{0.001, {}});
  const auto stats = m.integrateScan({0, 0, 0}, cloudOf({{1e7f, 0, 0}, {0.5f, 0, 0}}));
  EXPECT_EQ(stats.skipped_nonfinite, 1u);
  EXPECT_EQ(stats.hit_voxels, 1u);
  EXPECT_EQ(m.occupancyAt(VoxelKey{500, 0, 0}), Occupancy::kOccupied);
}

}  // namespace
}  // namespace sonomap::map
