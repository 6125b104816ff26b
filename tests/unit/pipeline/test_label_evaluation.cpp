// Label scoring: confusion matrix arithmetic, score-as rules, and voxel ground truth on the
// synthetic office, where the labels and hence every expected score are known.

#include <gtest/gtest.h>

#include <cmath>

#include "sonomap/io/synthetic_scene.hpp"
#include "sonomap/pipeline/geometry_mapping.hpp"
#include "sonomap/pipeline/label_evaluation.hpp"
#include "support/small_office.hpp"

namespace sonomap::pipeline {
namespace {

TEST(ConfusionMatrix, AccuracyRecallIoU) {
  ConfusionMatrix m;
  m.add(0, 0, 8);                // wall right 8x
  m.add(0, 5, 2);                // wall called furniture 2x
  m.add(5, 5, 3);                // furniture right 3x
  m.add(5, kUnknownLabel, 1);    // furniture without a label: wrong
  m.add(kUnknownLabel, 0, 100);  // no truth: never counted
  EXPECT_EQ(m.total(), 14u);
  EXPECT_DOUBLE_EQ(m.accuracy(), 11.0 / 14.0);
  EXPECT_DOUBLE_EQ(m.recall(0), 0.8);
  EXPECT_DOUBLE_EQ(m.recall(5), 0.75);
  EXPECT_TRUE(std::isnan(m.recall(1)));
  EXPECT_DOUBLE_EQ(m.iou(0), 8.0 / 10.0);            // TP 8, FN 2, FP 0
  EXPECT_DOUBLE_EQ(m.iou(5), 3.0 / (4.0 + 2.0));     // TP 3, FN 1, FP 2
  EXPECT_DOUBLE_EQ(m.meanIoU(), (0.8 + 0.5) / 2.0);  // only categories in the truth
  EXPECT_EQ(m.count(5, ConfusionMatrix::kUnknownColumn), 1u);
  ConfusionMatrix twice = m;
  twice.merge(m);
  EXPECT_EQ(twice.total(), 28u);
  EXPECT_DOUBLE_EQ(twice.accuracy(), m.accuracy());
  EXPECT_NE(m.table().find("furniture"), std::string::npos);
  EXPECT_EQ(ConfusionMatrix().accuracy(), 0.0);
}

TEST(ScoreAs, RulesByNameOrId) {
  ScoreAs s;
  EXPECT_EQ(s(4), 4);
  ASSERT_TRUE(s.parseRule("door=wall"));
  ASSERT_TRUE(s.parseRule("6=5"));
  EXPECT_EQ(s(4), 0);
  EXPECT_EQ(s(6), 5);
  EXPECT_EQ(s(kUnknownLabel), kUnknownLabel);
  EXPECT_EQ(s.describe(), "door=wall, electronics=furniture");
  for (const char* bad : {"door", "door=", "sofa=wall", "9=0", "door=unknown"}) {
    const Status st = s.parseRule(bad);
    ASSERT_FALSE(st) << bad;
    EXPECT_NE(st.error().message.find(bad), std::string::npos) << st.error().message;
  }
}

TEST(VoxelTruth, MajorityPerVoxelAndUnlabelledVoxelsSkipped) {
  map::VoxelMap m;  // 5 cm
  PointCloud cloud;
  // Voxel A (0.01..): 2 wall, 1 floor points -> truth wall. Voxel B: 1 chair, 2 unlabelled ->
  // not scored. Voxel C: 1 furniture, map predicts chair.
  cloud.points = {{0.01f, 0.01f, 0.01f}, {0.02f, 0.01f, 0.01f}, {0.03f, 0.01f, 0.01f},
                  {0.51f, 0.01f, 0.01f}, {0.52f, 0.01f, 0.01f}, {0.53f, 0.01f, 0.01f},
                  {1.01f, 0.01f, 0.01f}};
  const std::vector<std::uint8_t> truth = {0, 0, 1, 7, kUnknownLabel, kUnknownLabel, 5};
  VoxelTruth vt(m.resolution_m());
  vt.add(cloud, truth);
  EXPECT_EQ(vt.voxels(), 3u);
  // The map: voxel A predicted wall, C chair.
  PointCloud predicted;
  predicted.points = {cloud.points[0], cloud.points[6]};
  predicted.categories = {0, 7};
  m.integrateScan({0.0f, 1.0f, 0.0f}, predicted);
  ConfusionMatrix c = vt.score(m, ScoreAs());
  EXPECT_EQ(c.total(), 2u);
  EXPECT_EQ(c.count(0, 0), 1u);
  EXPECT_EQ(c.count(5, 7), 1u);
  ScoreAs chair_is_furniture;
  ASSERT_TRUE(chair_is_furniture.parseRule("chair=furniture"));
  EXPECT_DOUBLE_EQ(vt.score(m, chair_is_furniture).accuracy(), 1.0);
  // A voxel the map never saw counts as unknown (wrong).
  VoxelTruth far(m.resolution_m());
  PointCloud unseen;
  unseen.points = {{3.0f, 3.0f, 3.0f}};
  far.add(unseen, {1});
  EXPECT_EQ(far.score(m, ScoreAs()).count(1, ConfusionMatrix::kUnknownColumn), 1u);
}

TEST(CompareMaterials, CountsChangedAndOneSidedVoxels) {
  const Eigen::Vector3f origin(0.0f, 0.0f, 0.0f);
  PointCloud a;
  a.points = {{1.01f, 0.01f, 0.01f}, {1.51f, 0.01f, 0.01f}, {2.01f, 0.01f, 0.01f}};
  a.categories = {0, 1, 5};
  map::VoxelMap before;
  before.integrateScan(origin, a);
  map::VoxelMap after;
  PointCloud b = a;
  b.categories = {0, 7, kUnknownLabel};  // same, changed, no material
  b.points.push_back({2.51f, 0.01f, 0.01f});
  b.categories.push_back(3);  // new voxel
  after.integrateScan(origin, b);
  auto c = compareMaterials(before, after);
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->compared, 2u);
  EXPECT_EQ(c->changed, 1u);
  EXPECT_DOUBLE_EQ(c->changedFraction(), 0.5);
  EXPECT_EQ(c->only_before, 1u);  // the voxel whose material became unknown
  EXPECT_EQ(c->only_after, 1u);
  map::MapOptions coarse;
  coarse.resolution_m = 0.1;
  EXPECT_FALSE(compareMaterials(before, map::VoxelMap(coarse)));
}

/// Maps `frames` of the office with `labeler` and scores the voxels against the ground truth.
ConfusionMatrix scoreOffice(const CloudLabeler& labeler, std::size_t frames) {
  const io::SyntheticSource source = test::smallOfficeSource(frames);
  map::MapOptions mo;
  mo.resolution_m = 0.1;
  map::VoxelMap m(mo);
  VoxelTruth truth(mo.resolution_m);
  GeometryMappingOptions options;
  options.labeler = [&](const Frame& frame, PointCloud& cloud_S) -> Status {
    const std::vector<std::uint8_t> point_truth = cloud_S.categories;  // from the frame
    if (Status s = labeler(frame, cloud_S); !s) return s;
    truth.add(io::transformCloud(cloud_S, frame.T_W_S), point_truth);
    return {};
  };
  EXPECT_TRUE(mapGeometry(source, m, options));
  return truth.score(m, ScoreAs());
}

TEST(VoxelTruth, SyntheticOfficeScoresTheLabelsItWasGiven) {
  // Ground-truth labels: every scored voxel right.
  const ConfusionMatrix exact = scoreOffice(groundTruthLabeler(), 6);
  ASSERT_GT(exact.total(), 1000u);
  EXPECT_DOUBLE_EQ(exact.accuracy(), 1.0);
  EXPECT_DOUBLE_EQ(exact.meanIoU(), 1.0);
  // Every floor point called wall: floor recall 0, every other category still 1.
  const CloudLabeler truth = groundTruthLabeler();
  const ConfusionMatrix swapped = scoreOffice(
      [&](const Frame& frame, PointCloud& cloud_S) -> Status {
        if (Status s = truth(frame, cloud_S); !s) return s;
        for (auto& c : cloud_S.categories) c = c == 1 ? 0 : c;
        return {};
      },
      6);
  ASSERT_GT(swapped.truthCount(1), 100u);
  EXPECT_EQ(swapped.count(1, 0), swapped.truthCount(1));
  EXPECT_DOUBLE_EQ(swapped.recall(1), 0.0);
  EXPECT_DOUBLE_EQ(swapped.recall(0), 1.0);
  // The floor voxels are all lost; a few mixed voxels (e.g. chair legs on the floor) may tip to
  // wall as well.
  const double floor_share =
      static_cast<double>(swapped.truthCount(1)) / static_cast<double>(swapped.total());
  EXPECT_LE(swapped.accuracy(), 1.0 - floor_share + 1e-12);
  EXPECT_GE(swapped.accuracy(), 1.0 - floor_share - 0.01);
}

}  // namespace
}  // namespace sonomap::pipeline
