#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <numbers>
#include <thread>

#include "sonomap/io/synthetic_scene.hpp"
#include "sonomap/map/map_file.hpp"
#include "sonomap/pipeline/realtime_mapping.hpp"
#include "support/small_office.hpp"

namespace sonomap::pipeline {
namespace {

map::MapOptions mapOptions() {
  map::MapOptions o;
  o.resolution_m = 0.1;
  return o;
}

TEST(KeyframeSelector, FirstFrameThenIntervalTranslationRotation) {
  KeyframeSelector s({.interval_frames = 3, .translation_m = 0.5, .rotation_deg = 30.0});
  const Transform origin = Transform::Identity();
  EXPECT_TRUE(s.due(origin));
  s.accept(origin);
  s.advance();
  EXPECT_FALSE(s.due(origin));
  s.advance();
  EXPECT_FALSE(s.due(origin));
  s.advance();
  EXPECT_TRUE(s.due(origin));  // 3 frames since the keyframe
  s.accept(origin);
  s.advance();
  Transform moved = Transform::Identity();
  moved.translation() = Eigen::Vector3d(0.3, 0.0, 0.0);
  EXPECT_FALSE(s.due(moved));
  moved.translation() = Eigen::Vector3d(0.3, 0.4, 0.0);  // 0.5 m
  EXPECT_TRUE(s.due(moved));
  Transform turned = Transform::Identity();
  turned.linear() = Eigen::AngleAxisd(29.0 * std::numbers::pi / 180.0, Eigen::Vector3d::UnitZ())
                        .toRotationMatrix();
  EXPECT_FALSE(s.due(turned));
  turned.linear() = Eigen::AngleAxisd(31.0 * std::numbers::pi / 180.0, Eigen::Vector3d::UnitZ())
                        .toRotationMatrix();
  EXPECT_TRUE(s.due(turned));
}

TEST(KeyframeSelector, ZeroIntervalUsesThePoseRuleOnly) {
  KeyframeSelector s({.interval_frames = 0, .translation_m = 1.0, .rotation_deg = 0.0});
  s.accept(Transform::Identity());
  for (int i = 0; i < 100; ++i) s.advance();
  EXPECT_FALSE(s.due(Transform::Identity()));
}

// As fast as possible (no drops), the real-time map equals geometry of every frame plus the
// labels of exactly the keyframes it chose, added to those frames' own points.
TEST(RealtimeMapping, EqualsGeometryPlusKeyframeLabels) {
  const auto source = test::smallOfficeSource(24);
  RealtimeOptions options;
  options.cloud.max_depth_m = 10.0;
  options.sensor_rate_hz = 0.0;
  options.keyframes = {.interval_frames = 4, .translation_m = 0.0, .rotation_deg = 0.0};
  options.labeler = groundTruthLabeler();
  map::VoxelMap realtime(mapOptions());
  auto stats = mapRealtime(source, realtime, options);
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->frames_offered, 24u);
  EXPECT_EQ(stats->frames_integrated, 24u);
  EXPECT_EQ(stats->frames_dropped, 0u);
  ASSERT_GE(stats->keyframes, 1u);
  EXPECT_LE(stats->keyframes, 6u);  // at most every 4th frame
  EXPECT_EQ(stats->keyframes, stats->keyframes_labelled);
  EXPECT_EQ(stats->keyframe_positions.front(), 0u);
  EXPECT_GT(stats->labels_added, 0u);
  EXPECT_EQ(stats->geometry_ms.size(), 24u);
  EXPECT_EQ(stats->labelling_ms.size(), stats->keyframes);

  // Reference: geometry and color of every frame without labels, then the keyframes' labels.
  map::VoxelMap reference(mapOptions());
  const CloudLabeler truth = groundTruthLabeler();
  std::size_t labels = 0;
  for (std::size_t p = 0; p < source.size(); ++p) {
    auto frame = source.read(p);
    ASSERT_TRUE(frame);
    auto scan = frameToWorldScan(*frame, options.cloud);
    ASSERT_TRUE(scan);
    scan->cloud_W.categories.clear();
    reference.integrateScan(scan->origin_W, scan->cloud_W, options.integration);
  }
  for (const std::size_t p : stats->keyframe_positions) {
    auto frame = source.read(p);
    ASSERT_TRUE(frame);
    auto scan = frameToWorldScan(*frame, options.cloud, truth);
    ASSERT_TRUE(scan);
    labels += reference.addLabels(scan->origin_W, scan->cloud_W);
  }
  EXPECT_EQ(labels, stats->labels_added);
  EXPECT_EQ(map::serializeMap(realtime), map::serializeMap(reference));
}

TEST(RealtimeMapping, WithoutLabelerFramesKeepTheirOwnCategories) {
  const auto source = test::smallOfficeSource(6);
  RealtimeOptions options;
  options.cloud.max_depth_m = 10.0;
  options.sensor_rate_hz = 0.0;
  map::VoxelMap realtime(mapOptions());
  auto stats = mapRealtime(source, realtime, options);
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->keyframes, 0u);

  GeometryMappingOptions offline;
  offline.cloud = options.cloud;
  map::VoxelMap reference(mapOptions());
  ASSERT_TRUE(mapGeometry(source, reference, offline));
  EXPECT_EQ(map::serializeMap(realtime), map::serializeMap(reference));
}

// A live sensor does not wait: when the mapper is slower, the queue drops the oldest frames.
TEST(RealtimeMapping, SlowMapperDropsFramesFromTheBoundedQueue) {
  const auto source = test::smallOfficeSource(30);
  RealtimeOptions options;
  options.cloud.max_depth_m = 10.0;
  options.sensor_rate_hz = 1000.0;
  options.queue_capacity = 2;
  options.preload = true;
  options.after_frame = [](std::size_t, const map::VoxelMap&) -> Status {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return {};
  };
  map::VoxelMap m(mapOptions());
  auto stats = mapRealtime(source, m, options);
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_EQ(stats->frames_offered, 30u);
  EXPECT_EQ(stats->frames_integrated + stats->frames_dropped, 30u);
  EXPECT_GE(stats->frames_dropped, 10u);
  EXPECT_GT(stats->preload_s, 0.0);
}

TEST(RealtimeMapping, LabelerErrorStopsTheRun) {
  const auto source = test::smallOfficeSource(8);
  RealtimeOptions options;
  options.sensor_rate_hz = 0.0;
  options.labeler = [](const Frame& frame, PointCloud&) -> Status {
    return makeError("frame {}: segmentation failed", frame.index);
  };
  map::VoxelMap m(mapOptions());
  auto stats = mapRealtime(source, m, options);
  ASSERT_FALSE(stats);
  EXPECT_EQ(stats.error().message, "frame 0: segmentation failed");
}

TEST(GeometryMapping, OfflineIsDeterministicAcrossRunsAndThreads) {
  const auto source = test::smallOfficeSource(10);
  GeometryMappingOptions options;
  options.cloud.max_depth_m = 10.0;
  options.integration.ray_subsampling = map::RaySubsampling::kPerEndpointOctant;
  std::string first;
  for (const int threads : {1, 2, 2}) {
    options.integration.threads = threads;
    map::VoxelMap m(mapOptions());
    ASSERT_TRUE(mapGeometry(source, m, options));
    const std::string bytes = map::serializeMap(m);
    if (first.empty()) first = bytes;
    EXPECT_EQ(bytes, first) << threads << " threads";
  }
}

TEST(GeometryMapping, AfterFrameCallbackEveryNFramesWithNextPosition) {
  const auto source = test::smallOfficeSource(10);
  GeometryMappingOptions options;
  options.frames = {2, 9};
  options.after_frame_every = 3;
  std::vector<std::size_t> calls;
  options.after_frame = [&](std::size_t next, const map::VoxelMap&) -> Status {
    calls.push_back(next);
    return {};
  };
  map::VoxelMap m(mapOptions());
  ASSERT_TRUE(mapGeometry(source, m, options));
  EXPECT_EQ(calls, (std::vector<std::size_t>{5, 8}));
}

TEST(GeometryMapping, ResumingFromAnIntermediateMapIsBitIdentical) {
  const auto source = test::smallOfficeSource(12);
  GeometryMappingOptions options;
  options.cloud.max_depth_m = 10.0;
  map::VoxelMap whole(mapOptions());
  ASSERT_TRUE(mapGeometry(source, whole, options));

  std::string checkpoint;
  options.frames = {0, 12};
  options.after_frame_every = 5;
  options.after_frame = [&](std::size_t next, const map::VoxelMap& m) -> Status {
    if (next == 5) checkpoint = map::serializeMap(m);
    return next == 5 ? Status(makeError("killed")) : Status{};
  };
  map::VoxelMap interrupted(mapOptions());
  ASSERT_FALSE(mapGeometry(source, interrupted, options));
  auto resumed = map::deserializeMap(checkpoint, "checkpoint");
  ASSERT_TRUE(resumed);
  options.after_frame = {};
  options.frames = {5, 12};
  ASSERT_TRUE(mapGeometry(source, *resumed, options));
  EXPECT_EQ(map::serializeMap(*resumed), map::serializeMap(whole));
}

TEST(MapGuard, ExtentStopsAtTheFirstPointOutside) {
  const auto source = test::smallOfficeSource(3);
  GeometryMappingOptions options;
  options.cloud.max_depth_m = 10.0;
  options.guard.extent_W = Eigen::AlignedBox3d(Eigen::Vector3d(2, 2, -1), Eigen::Vector3d(7, 5, 3));
  map::VoxelMap m(mapOptions());
  auto stats = mapGeometry(source, m, options);
  ASSERT_FALSE(stats);
  // Frame 0 looks at the part of the room inside the box; frame 1 sees beyond it.
  EXPECT_EQ(stats.error().message.rfind("frame 1: point ", 0), 0u) << stats.error().message;
  EXPECT_NE(stats.error().message.find("outside the map extent [2.00, 2.00, -1.00] .. [7.00, "
                                       "5.00, 3.00] m (map.extent_m)"),
            std::string::npos)
      << stats.error().message;
  // Checked before integrating: the map holds frame 0 only.
  GeometryMappingOptions first = options;
  first.frames = {0, 1};
  map::VoxelMap frame0(mapOptions());
  ASSERT_TRUE(mapGeometry(source, frame0, first));
  EXPECT_EQ(map::serializeMap(m), map::serializeMap(frame0));

  options.guard.extent_W =
      Eigen::AlignedBox3d(Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(8, 8, 4));
  map::VoxelMap inside(mapOptions());
  EXPECT_TRUE(mapGeometry(source, inside, options));
}

TEST(MapGuard, MemoryLimitStopsWithTheSizes) {
  const auto source = test::smallOfficeSource(3);
  GeometryMappingOptions options;
  options.cloud.max_depth_m = 10.0;
  options.guard.max_memory_bytes = 16 * 1024;
  map::VoxelMap m(mapOptions());
  auto stats = mapGeometry(source, m, options);
  ASSERT_FALSE(stats);
  EXPECT_NE(stats.error().message.find("frame 0: the map uses "), std::string::npos)
      << stats.error().message;
  EXPECT_NE(stats.error().message.find("above the limit of 0.02 MiB (map.max_memory_mib)"),
            std::string::npos)
      << stats.error().message;
}

}  // namespace
}  // namespace sonomap::pipeline
