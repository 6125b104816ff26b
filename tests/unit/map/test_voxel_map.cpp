#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "sonomap/map/voxel_map.hpp"
#include "support/octomap_oracle.hpp"

namespace sonomap::map {
namespace {

PointCloud cloudOf(std::initializer_list<Eigen::Vector3f> points) {
  PointCloud c;
  for (const auto& p : points) c.points.push_back(p);
  return c;
}

TEST(VoxelMap, EachVoxelUpdatedOncePerScanAndHitsWinOverFree) {
  VoxelMap m(MapOptions{0.1, {}});
  const float miss = m.model().miss, hit = m.model().hit;
  // Two rays share their first voxels; the first ray's end voxel lies on the second ray.
  const Eigen::Vector3f origin(0.05f, 0.05f, 0.05f);
  const auto stats =
      m.integrateScan(origin, cloudOf({{0.35f, 0.05f, 0.05f}, {0.75f, 0.06f, 0.05f}}));
  EXPECT_EQ(stats.hit_voxels, 2u);
  EXPECT_EQ(m.voxel({0, 0, 0})->log_odds, miss);  // crossed by both rays, updated once
  EXPECT_EQ(m.voxel({1, 0, 0})->log_odds, miss);
  EXPECT_EQ(m.voxel({3, 0, 0})->log_odds, hit);  // endpoint of ray 1, free along ray 2: hit wins
  EXPECT_EQ(m.voxel({7, 0, 0})->log_odds, hit);
  EXPECT_EQ(m.occupancyAt(Eigen::Vector3d(0.35, 0.05, 0.05)), Occupancy::kOccupied);
  EXPECT_EQ(m.occupancyAt(Eigen::Vector3d(0.15, 0.05, 0.05)), Occupancy::kFree);
  EXPECT_EQ(m.occupancyAt(Eigen::Vector3d(0.15, 0.55, 0.05)), Occupancy::kUnknown);
  EXPECT_FALSE(m.voxel({8, 0, 0}).has_value());
}

TEST(VoxelMap, ForEachBlockVisitsEveryBlockOnceInCreationOrder) {
  VoxelMap m(MapOptions{0.1, {}});
  // Voxel keys in three blocks (8 voxels a side), created in the order b, a, c; the third
  // voxel is in block b again and creates nothing.
  const std::vector<VoxelKey> created = {{8, 0, 0}, {-1, 0, 0}, {9, 1, 0}, {0, 0, 16}};
  const float occupied = m.model().threshold + 1.0f, free = m.model().threshold - 1.0f;
  for (std::size_t i = 0; i < created.size(); ++i) {
    m.setLogOdds(created[i], i % 2 == 0 ? occupied : free);
  }
  const std::vector<VoxelKey> expected = {{1, 0, 0}, {-1, 0, 0}, {0, 0, 2}};
  auto blockKeys = [](const VoxelMap& map) {
    std::vector<VoxelKey> keys;
    map.forEachBlock([&](const VoxelKey& k, const VoxelBlock&) { keys.push_back(k); });
    return keys;
  };
  EXPECT_EQ(blockKeys(m), expected);
  const VoxelMap copied = m.copy();
  EXPECT_EQ(blockKeys(copied), expected);
  EXPECT_EQ(copied.voxel({9, 1, 0})->log_odds, occupied);  // the copy's list points at its blocks
  const MapStats s = m.stats();
  EXPECT_EQ(s.blocks, 3u);
  EXPECT_EQ(s.observed_voxels, 4u);
  EXPECT_EQ(s.occupied_voxels, 2u);
  EXPECT_EQ(s.free_voxels, 2u);
  VoxelMap moved = std::move(m);
  EXPECT_EQ(blockKeys(moved), expected);
  moved.clear();
  EXPECT_TRUE(blockKeys(moved).empty());
  EXPECT_EQ(moved.stats().blocks, 0u);
  moved.setLogOdds({0, 0, 0}, occupied);
  const std::vector<VoxelKey> only_origin_block = {{0, 0, 0}};
  EXPECT_EQ(blockKeys(moved), only_origin_block);
}

TEST(VoxelMap, ClampsAtTheModelBounds) {
  VoxelMap m(MapOptions{0.1, {}});
  const Eigen::Vector3f origin(0.05f, 0.05f, 0.05f);
  for (int i = 0; i < 30; ++i) m.integrateScan(origin, cloudOf({{0.55f, 0.05f, 0.05f}}));
  EXPECT_FLOAT_EQ(m.voxel({5, 0, 0})->log_odds, logOdds(0.971));
  EXPECT_FLOAT_EQ(m.voxel({2, 0, 0})->log_odds, logOdds(0.1192));
}

TEST(VoxelMap, MaxRangeMarksFreeUpToRangeAndNoHit) {
  VoxelMap m(MapOptions{0.1, {}});
  IntegrationOptions options;
  options.max_range_m = 0.5;
  const auto stats =
      m.integrateScan({0.05f, 0.05f, 0.05f}, cloudOf({{2.05f, 0.05f, 0.05f}}), options);
  EXPECT_EQ(stats.beyond_max_range, 1u);
  EXPECT_EQ(stats.hit_voxels, 0u);
  EXPECT_EQ(m.occupancyAt(VoxelKey{4, 0, 0}), Occupancy::kFree);
  EXPECT_EQ(m.occupancyAt(VoxelKey{5, 0, 0}), Occupancy::kUnknown);  // the truncated end's voxel
  EXPECT_EQ(m.occupancyAt(VoxelKey{20, 0, 0}), Occupancy::kUnknown);
}

TEST(VoxelMap, SkipsNonFinitePointsAndCountsThem) {
  VoxelMap m(MapOptions{0.1, {}});
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const auto stats = m.integrateScan({0, 0, 0}, cloudOf({{nan, 0, 0}, {0, inf, 0}, {0.5f, 0, 0}}));
  EXPECT_EQ(stats.skipped_nonfinite, 2u);
  EXPECT_EQ(stats.hit_voxels, 1u);
  const auto none = m.integrateScan({nan, 0, 0}, cloudOf({{0.5f, 0, 0}}));
  EXPECT_EQ(none.skipped_nonfinite, 1u);
  EXPECT_EQ(none.hit_voxels, 0u);
}

TEST(VoxelMap, ColorIsRunningMeanAndHistogramCountsPoints) {
  VoxelMap m(MapOptions{0.1, {}});
  PointCloud c = cloudOf({{0.51f, 0.01f, 0.01f}, {0.52f, 0.02f, 0.02f}, {0.53f, 0.03f, 0.03f}});
  c.colors = {{10, 20, 30}, {20, 40, 60}, {30, 60, 91}};
  c.categories = {5, 5, 1};
  m.integrateScan({0.05f, 0.05f, 0.05f}, c);
  const auto v = m.voxel({5, 0, 0});
  ASSERT_TRUE(v && v->attributes);
  EXPECT_EQ(v->color(), (Rgb8{20, 40, 60}));  // (30+60+91)/3 = 60.33 -> 60
  EXPECT_EQ(v->material(), 5);
  EXPECT_FLOAT_EQ(v->confidence(), 2.0f / 3.0f);
  // Free voxels carry no attributes.
  EXPECT_EQ(m.voxel({1, 0, 0})->attributes, nullptr);
  EXPECT_EQ(m.stats().attribute_voxels, 1u);
}

TEST(MaterialHistogram, TieRuleUnknownAndSaturation) {
  MaterialHistogram h;
  EXPECT_EQ(h.material(), kUnknownLabel);
  EXPECT_EQ(h.confidence(), 0.0f);
  h.add(kUnknownLabel);
  h.add(kUnknownLabel);
  EXPECT_EQ(h.material(), kUnknownLabel);  // unknown never wins
  h.add(6);
  h.add(2);
  EXPECT_EQ(h.material(), 2);  // tie between 2 and 6: the lower id
  EXPECT_FLOAT_EQ(h.confidence(), 0.25f);
  h.add(6);
  EXPECT_EQ(h.material(), 6);
  h.add(200);  // out of range counts as unknown
  EXPECT_EQ(h.count(MaterialHistogram::kUnknownBin), 3);

  // 8-bit counts: a bin about to pass 255 halves every bin first, never wrapping.
  MaterialHistogram s;
  for (int i = 0; i < 70000; ++i) s.add(0);
  EXPECT_EQ(s.count(0), 70000 % 128 + 128);  // 255 -> 127, then +1 per point up to 255 again
  for (int i = 0; i < 100; ++i) s.add(3);
  EXPECT_EQ(s.count(3), 100);
  EXPECT_EQ(s.material(), 0);
  // Ratios survive the halving: 3 wall points for each chair point, many times over.
  MaterialHistogram r;
  for (int i = 0; i < 4000; ++i) r.add(i % 4 == 3 ? 7 : 0);
  EXPECT_EQ(r.material(), 0);
  EXPECT_NEAR(static_cast<double>(r.count(7)) / r.count(0), 1.0 / 3.0, 0.02);
}

TEST(MaterialHistogram, WeightedLabelsOutvoteUnweightedOnes) {
  MaterialHistogram h;
  for (int i = 0; i < 3; ++i) h.add(0);
  h.add(5, 4);
  EXPECT_EQ(h.count(5), 4);
  EXPECT_EQ(h.material(), 5);
  MaterialHistogram s;                          // saturation with weights halves first, never wraps
  for (int i = 0; i < 5000; ++i) s.add(1, 16);  // the largest confidence weight (1 + 15)
  EXPECT_GE(s.count(1), 255 / 2 - 16);
  EXPECT_LE(s.count(1), 255);
  EXPECT_EQ(s.material(), 1);
  s.add(1, 255);
  EXPECT_EQ(s.count(1), 255);
}

TEST(VoxelMap, LabelWeightsFeedTheHistogram) {
  // Three unsure wall points and one confident chair point in one voxel: with weights (fusion by
  // confidence) the chair wins, without them the wall does; integrateScan and addLabels agree.
  PointCloud cloud;
  cloud.points = {
      {1.01f, 0.01f, 0.01f}, {1.02f, 0.01f, 0.01f}, {1.03f, 0.01f, 0.01f}, {1.04f, 0.01f, 0.01f}};
  cloud.categories = {0, 0, 0, 7};
  const Eigen::Vector3f origin = Eigen::Vector3f::Zero();
  VoxelMap counted;
  counted.integrateScan(origin, cloud);
  const VoxelKey key = counted.keyOf({1.02, 0.01, 0.01});
  EXPECT_EQ(counted.voxel(key)->material(), 0);
  cloud.label_weights = {2, 2, 2, 16};
  VoxelMap weighted;
  weighted.integrateScan(origin, cloud);
  EXPECT_EQ(weighted.voxel(key)->material(), 7);
  EXPECT_EQ(weighted.voxel(key)->attributes->histogram.count(7), 16);
  PointCloud geometry = cloud;
  geometry.categories.clear();
  VoxelMap later;
  later.integrateScan(origin, geometry);
  EXPECT_EQ(later.addLabels(origin, cloud), 4u);
  EXPECT_EQ(later.voxel(key)->attributes->histogram, weighted.voxel(key)->attributes->histogram);
}

TEST(VoxelAttributes, ColorCountSaturatesWithoutChangingTheMean) {
  VoxelAttributes a;
  for (int i = 0; i < 200000; ++i) a.addColor({255, 150, 1});
  EXPECT_EQ(a.color(), (Rgb8{255, 150, 1}));
  EXPECT_GE(a.color_count, 128);
  EXPECT_LE(a.color_count, VoxelAttributes::kMaxColorCount);
  EXPECT_LE(a.sum_r, 255u * a.color_count);  // the invariant the map file checks
  // Up to 254 points the color is their exact mean.
  VoxelAttributes b;
  for (int i = 0; i < 254; ++i) b.addColor({static_cast<std::uint8_t>(i), 0, 0});
  EXPECT_EQ(b.color().r, 127);  // (0 + ... + 253) / 254 = 126.5, rounded
  EXPECT_EQ(b.color_count, 254);
  // Then recent points weigh more: 254 more of 200 move it most of the way.
  for (int i = 0; i < 254; ++i) b.addColor({200, 0, 0});
  EXPECT_GT(b.color().r, 170);
  EXPECT_LT(b.color().r, 200);
}

// Where the surface lies inside a voxel, for the volume and area analysis: the mean of the points
// that fell in it, relative to the voxel's centre, in voxel units.
TEST(VoxelMap, SurfacePositionIsTheMeanOfTheVoxelsPoints) {
  VoxelMap m(MapOptions{0.1, {}});
  // Voxel (5, 0, 0) spans x in [0.5, 0.6): points at 0.51, 0.52, 0.53 have mean 0.52, which is
  // 0.2 - 0.5 = -0.3 voxel from the centre; y and z: mean 0.02 -> -0.3 too.
  PointCloud c = cloudOf({{0.51f, 0.01f, 0.01f}, {0.52f, 0.02f, 0.02f}, {0.53f, 0.03f, 0.03f}});
  c.colors = {{10, 20, 30}, {20, 40, 60}, {30, 60, 91}};
  m.integrateScan({0.05f, 0.05f, 0.05f}, c);
  const auto* a = m.voxel({5, 0, 0})->attributes;
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(a->surface_count, 3);
  for (int axis = 0; axis < 3; ++axis) EXPECT_NEAR(a->surfaceOffset(axis), -0.3, 1.0 / 254);
  // A voxel without points knows no position: the centre.
  VoxelAttributes none;
  EXPECT_EQ(none.surfaceOffset(0), 0.0);
}

TEST(VoxelAttributes, SurfacePositionIsARunningMeanThatSaturatesLikeTheColor) {
  VoxelAttributes a;
  for (int i = 0; i < 100000; ++i) a.addSurfacePoint(0.5f, -0.5f, 0.1f);
  EXPECT_NEAR(a.surfaceOffset(0), 0.5, 1e-9);  // 127 steps
  EXPECT_NEAR(a.surfaceOffset(1), -0.5, 1e-9);
  EXPECT_NEAR(a.surfaceOffset(2), 0.1, 0.5 / 254);
  EXPECT_GE(a.surface_count, 128);
  EXPECT_LE(a.surface_count, VoxelAttributes::kMaxColorCount);
  // Points on a plane at -0.2 spread evenly across the voxel: the mean is the plane.
  VoxelAttributes b;
  for (int i = 0; i < 600; ++i) {
    const float t = static_cast<float>(i % 20) / 20.0f - 0.475f;
    b.addSurfacePoint(t, 0.3f * t, -0.2f);
  }
  EXPECT_NEAR(b.surfaceOffset(2), -0.2, 0.5 / 254);
  EXPECT_NEAR(b.surfaceOffset(0), 0.0, 0.03);
  // Depth noise of +-0.3 voxel across the plane (Kinect at 3 m, 5 cm voxels) averages out.
  VoxelAttributes noisy;
  for (int i = 0; i < 1000; ++i) {
    const float noise = 0.3f * static_cast<float>((i * 7) % 11 - 5) / 5.0f;
    noisy.addSurfacePoint(0.0f, 0.0f, -0.1f + noise);
  }
  EXPECT_NEAR(noisy.surfaceOffset(2), -0.1, 0.02);
  // Out-of-range input (a point a hair outside its voxel from rounding) is clamped.
  VoxelAttributes c;
  c.addSurfacePoint(0.7f, -3.0f, 0.0f);
  EXPECT_EQ(c.surface_offset[0], 127);
  EXPECT_EQ(c.surface_offset[1], -127);
}

TEST(MapOptions, ValidateRejectsBadValues) {
  EXPECT_TRUE(MapOptions{}.validate().ok());
  EXPECT_FALSE((MapOptions{0.0, {}}).validate().ok());
  EXPECT_FALSE((MapOptions{std::nan(""), {}}).validate().ok());
  MapOptions o;
  o.occupancy.prob_hit = 0.4;
  EXPECT_FALSE(o.validate().ok());
  o = {};
  o.occupancy.clamp_min = 0.99;
  EXPECT_FALSE(o.validate().ok());
}

// Random scans of a synthetic room from several origins: every voxel's log-odds must equal
// OctoMap's after each scan (same clouds, same origin, same parameters).
class OctomapEquivalence : public ::testing::TestWithParam<std::tuple<double, double, int, bool>> {
};

TEST_P(OctomapEquivalence, VoxelForVoxel) {
  const auto [resolution, max_range, threads, dense] = GetParam();
  MapOptions options{resolution, {}};
  VoxelMap ours(options);
  auto theirs = test::makeOcTree(options);
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int scan = 0; scan < 4; ++scan) {
    const Eigen::Vector3f origin(0.3f * u(rng), 0.3f * u(rng), 1.0f + 0.2f * u(rng));
    PointCloud cloud;
    for (int i = 0; i < 20000; ++i) {
      // Points on the walls of a 4 x 3 x 2.5 m box, plus some in the middle (furniture).
      Eigen::Vector3f p(2.0f * u(rng), 1.5f * u(rng), 1.25f + 1.25f * u(rng));
      const int face = i % 7;
      if (face < 2)
        p.x() = face == 0 ? -2.0f : 2.0f;
      else if (face < 4)
        p.y() = face == 2 ? -1.5f : 1.5f;
      else if (face < 6)
        p.z() = face == 4 ? 0.0f : 2.5f;
      cloud.points.push_back(p);
    }
    IntegrationOptions io;
    io.max_range_m = max_range;
    io.threads = threads;
    if (!dense) io.dense_grid_max_voxels = 0;  // force the per-block scratch path
    ours.integrateScan(origin, cloud, io);
    theirs->insertPointCloud(test::toOctomap(cloud), {origin.x(), origin.y(), origin.z()},
                             max_range);
    const auto a = test::sonomapVoxels(ours);
    const auto b = test::octomapVoxels(*theirs);
    ASSERT_EQ(a.size(), b.size()) << "scan " << scan;
    EXPECT_EQ(test::logOddsMismatches(ours, *theirs), 0u) << "scan " << scan;
  }
  const auto agreement = test::compareOccupied(ours, *theirs);
  EXPECT_GT(agreement.theirs_occupied, 1000u);
  EXPECT_DOUBLE_EQ(agreement.iou(), 1.0);
}

// The last two force the per-block scratch path (dense grid disabled).
INSTANTIATE_TEST_SUITE_P(
    ResolutionsRangesThreads, OctomapEquivalence,
    ::testing::Values(std::make_tuple(0.1, -1.0, 1, true), std::make_tuple(0.05, -1.0, 2, true),
                      std::make_tuple(0.05, 1.5, 1, true), std::make_tuple(0.07, 2.0, 2, true),
                      std::make_tuple(0.05, -1.0, 1, false), std::make_tuple(0.07, 2.0, 2, false)));

}  // namespace
}  // namespace sonomap::map

namespace sonomap::map {
namespace {

// Octant subsampling casts a subset of OctoMap's rays: after one scan into empty maps, every
// voxel it marks free is free in OctoMap, and the hits are identical.
TEST(RaySubsampling, OctantRaysAreASubsetOfOctomapRays) {
  MapOptions options{0.05, {}};
  VoxelMap ours(options);
  auto theirs = test::makeOcTree(options);
  PointCloud cloud;
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int i = 0; i < 40000; ++i)
    cloud.points.emplace_back(2.0f + 0.02f * u(rng), 0.8f * u(rng), 0.8f * u(rng));
  IntegrationOptions io;
  io.ray_subsampling = RaySubsampling::kPerEndpointOctant;
  ours.integrateScan({0, 0, 0}, cloud, io);
  theirs->insertPointCloud(test::toOctomap(cloud), {0, 0, 0});
  const auto b = test::octomapVoxels(*theirs);
  std::size_t ours_free = 0, theirs_free = 0;
  ours.forEachObserved([&](const VoxelView& v) {
    const auto it = b.find(v.key);
    ASSERT_NE(it, b.end());
    EXPECT_EQ(it->second, v.log_odds);
    if (v.log_odds < 0) ++ours_free;
  });
  for (const auto& [key, value] : b) theirs_free += value < 0 ? 1 : 0;
  EXPECT_LE(ours_free, theirs_free);
  EXPECT_GT(static_cast<double>(ours_free), 0.9 * static_cast<double>(theirs_free));
}

}  // namespace
}  // namespace sonomap::map
