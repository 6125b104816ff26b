// 7-Scenes RedKitchen frames 0-49 at 5 cm and 2 cm into this map and into liboctomap's
// OcTree::insertPointCloud (same clouds, same origins, same parameters).

#include <gtest/gtest.h>

#include "sonomap/io/frame_source.hpp"
#include "sonomap/pipeline/geometry_mapping.hpp"
#include "support/octomap_oracle.hpp"
#include "support/shared_data.hpp"

namespace sonomap {
namespace {

class Mapping7Scenes : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto dir = test::sharedPath("data/7scenes-redkitchen");
    if (!dir) return;
    auto source = io::openDataset(*dir);
    ASSERT_TRUE(source.ok()) << source.error().message;
    scans_ = new std::vector<pipeline::WorldScan>();
    io::CloudOptions cloud;  // full 640x480, depth 0.1-4 m
    for (std::size_t i = 0; i < 50; ++i) {
      auto frame = (*source)->read(i);
      ASSERT_TRUE(frame.ok()) << frame.error().message;
      auto scan = pipeline::frameToWorldScan(*frame, cloud);
      ASSERT_TRUE(scan.ok()) << scan.error().message;
      scans_->push_back(std::move(*scan));
    }
    map::MapOptions options{0.05, {}};
    octree_ = test::makeOcTree(options).release();
    for (const auto& s : *scans_) {
      octree_->insertPointCloud(test::toOctomap(s.cloud_W),
                                {s.origin_W.x(), s.origin_W.y(), s.origin_W.z()});
    }
  }
  static void TearDownTestSuite() {
    delete scans_;
    delete octree_;
    delete octree_2cm_;
    scans_ = nullptr;
    octree_ = nullptr;
    octree_2cm_ = nullptr;
  }

  static map::VoxelMap integrate(const map::IntegrationOptions& options, double resolution = 0.05) {
    map::VoxelMap m(map::MapOptions{resolution, {}});
    for (const auto& s : *scans_) m.integrateScan(s.origin_W, s.cloud_W, options);
    return m;
  }
  // The 2 cm tree, built on first use (~40 s of OctoMap).
  static const octomap::OcTree& octree2cm() {
    if (octree_2cm_ == nullptr) {
      octree_2cm_ = test::makeOcTree(map::MapOptions{0.02, {}}).release();
      for (const auto& s : *scans_) {
        octree_2cm_->insertPointCloud(test::toOctomap(s.cloud_W),
                                      {s.origin_W.x(), s.origin_W.y(), s.origin_W.z()});
      }
    }
    return *octree_2cm_;
  }

  static std::vector<pipeline::WorldScan>* scans_;
  static octomap::OcTree* octree_;
  static octomap::OcTree* octree_2cm_;
};
std::vector<pipeline::WorldScan>* Mapping7Scenes::scans_ = nullptr;
octomap::OcTree* Mapping7Scenes::octree_ = nullptr;
octomap::OcTree* Mapping7Scenes::octree_2cm_ = nullptr;

TEST_F(Mapping7Scenes, ExactRaysMatchOctomapVoxelForVoxel) {
  SONOMAP_REQUIRE_SHARED(dir, "data/7scenes-redkitchen");
  ASSERT_NE(scans_, nullptr);
  EXPECT_GT((*scans_)[0].cloud_W.size(), 250000u);  // full-resolution clouds
  map::IntegrationOptions options;
  options.threads = 2;
  const map::VoxelMap ours = integrate(options);
  const auto agreement = test::compareOccupied(ours, *octree_);
  EXPECT_GT(agreement.theirs_occupied, 4000u);
  EXPECT_GE(agreement.iou(), 0.99);
  // Stronger than the IoU: every known voxel has OctoMap's log-odds, bit for bit.
  const auto a = test::sonomapVoxels(ours);
  const auto b = test::octomapVoxels(*octree_);
  EXPECT_EQ(a.size(), b.size());
  std::size_t differ = 0;
  for (const auto& [key, value] : b) {
    const auto it = a.find(key);
    differ += (it == a.end() || it->second != value) ? 1 : 0;
  }
  EXPECT_EQ(differ, 0u);
}

TEST_F(Mapping7Scenes, OctantSubsampledRaysKeepOccupiedIouAbove099) {
  SONOMAP_REQUIRE_SHARED(dir, "data/7scenes-redkitchen");
  ASSERT_NE(scans_, nullptr);
  map::IntegrationOptions options;
  options.ray_subsampling = map::RaySubsampling::kPerEndpointOctant;
  const map::VoxelMap ours = integrate(options);
  const auto agreement = test::compareOccupied(ours, *octree_);
  EXPECT_GE(agreement.iou(), 0.99)
      << "ours " << agreement.ours_occupied << ", octomap " << agreement.theirs_occupied
      << ", both " << agreement.both_occupied;
  // Subsampled rays are a subset of OctoMap's: never more known voxels than OctoMap.
  EXPECT_LE(ours.stats().observed_voxels, test::octomapVoxels(*octree_).size());
}

TEST_F(Mapping7Scenes, OctantSubsampledRaysAt2cmKeepOccupiedIouAbove099) {
  SONOMAP_REQUIRE_SHARED(dir, "data/7scenes-redkitchen");
  ASSERT_NE(scans_, nullptr);
  map::IntegrationOptions options;
  options.ray_subsampling = map::RaySubsampling::kPerEndpointOctant;
  const map::VoxelMap ours = integrate(options, 0.02);
  const auto agreement = test::compareOccupied(ours, octree2cm());
  EXPECT_GT(agreement.theirs_occupied, 30000u);
  EXPECT_GE(agreement.iou(), 0.99)
      << "ours " << agreement.ours_occupied << ", octomap " << agreement.theirs_occupied
      << ", both " << agreement.both_occupied;
  EXPECT_LE(ours.stats().observed_voxels, test::octomapVoxels(octree2cm()).size());
  // Deterministic and independent of the thread count.
  options.threads = 2;
  EXPECT_EQ(test::sonomapVoxels(integrate(options, 0.02)), test::sonomapVoxels(ours));
}

TEST_F(Mapping7Scenes, ExactRaysAt2cmMatchOctomapVoxelForVoxel) {
  SONOMAP_REQUIRE_SHARED(dir, "data/7scenes-redkitchen");
  ASSERT_NE(scans_, nullptr);
  const map::VoxelMap ours = integrate(map::IntegrationOptions{}, 0.02);
  const auto a = test::sonomapVoxels(ours);
  const auto b = test::octomapVoxels(octree2cm());
  EXPECT_EQ(a.size(), b.size());
  std::size_t differ = 0;
  for (const auto& [key, value] : b) {
    const auto it = a.find(key);
    differ += (it == a.end() || it->second != value) ? 1 : 0;
  }
  EXPECT_EQ(differ, 0u);
}

}  // namespace
}  // namespace sonomap
