#include <gtest/gtest.h>

#include <unistd.h>
#include <filesystem>
#include <fstream>

#include "sonomap/io/seven_scenes.hpp"
#include "sonomap/io/synthetic_scene.hpp"
#include "sonomap/map/map_file.hpp"
#include "sonomap/pipeline/checkpoint.hpp"
#include "sonomap/pipeline/mapping_session.hpp"
#include "sonomap/pipeline/perception_labeling.hpp"
#include "support/shared_data.hpp"
#include "support/small_office.hpp"

namespace sonomap::pipeline {
namespace {

namespace fs = std::filesystem;

map::MapOptions mapOptions() {
  map::MapOptions o;
  o.resolution_m = 0.1;
  return o;
}

SessionOptions sessionOptions() {
  SessionOptions o;
  o.cloud.max_depth_m = 10.0;
  o.labeler = groundTruthLabeler();
  return o;
}

// The reference: every frame back-projected, labelled and integrated in order, one thread.
map::VoxelMap sequentialMap(const io::FrameSource& source, const SessionOptions& options) {
  map::VoxelMap m(mapOptions());
  for (std::size_t p = 0; p < source.size(); ++p) {
    auto frame = source.read(p);
    EXPECT_TRUE(frame);
    auto scan = frameToWorldScan(*frame, options.cloud, options.labeler);
    EXPECT_TRUE(scan);
    m.integrateScan(scan->origin_W, scan->cloud_W, options.integration);
  }
  return m;
}

Frame frameAt(const io::FrameSource& source, std::size_t position) {
  auto frame = source.read(position);
  EXPECT_TRUE(frame) << frame.error().message;
  return std::move(*frame);
}

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("sonomap_session_" + std::to_string(::getpid()));
  TempDir() {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

TEST(MappingSession, OfflineFramesPushedOneByOneEqualTheSequentialMap) {
  const auto source = test::smallOfficeSource(8);
  SessionOptions options = sessionOptions();
  std::size_t progress_calls = 0;
  std::size_t last_done = 0;
  options.frames_expected = 8;
  options.progress = [&](std::size_t done, std::size_t total) {
    ++progress_calls;
    last_done = done;
    EXPECT_EQ(total, 8u);
  };
  MappingSession session(map::VoxelMap(mapOptions()), options);
  for (std::size_t p = 0; p < source.size(); ++p) {
    ASSERT_TRUE(session.addFrame(frameAt(source, p)));
  }
  auto stats = session.finish();
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_FALSE(stats->realtime);
  EXPECT_EQ(stats->frames_added, 8u);
  EXPECT_EQ(stats->frames_integrated, 8u);
  EXPECT_EQ(stats->offline.frames, 8u);
  EXPECT_GT(stats->points, 0u);
  EXPECT_EQ(progress_calls, 8u);
  EXPECT_EQ(last_done, 8u);
  EXPECT_EQ(map::serializeMap(session.map()), map::serializeMap(sequentialMap(source, options)));
  // finish() again returns the same; a frame after it is refused.
  auto again = session.finish();
  ASSERT_TRUE(again);
  EXPECT_EQ(again->frames_integrated, 8u);
  const Status late = session.addFrame(frameAt(source, 0));
  ASSERT_FALSE(late);
  EXPECT_NE(late.error().message.find("after finish()"), std::string::npos);
}

TEST(MappingSession, SnapshotsCopyTheMapBetweenIntegrations) {
  const auto source = test::smallOfficeSource(6);
  MappingSession session(map::VoxelMap(mapOptions()), sessionOptions());
  EXPECT_EQ(session.snapshot().stats().observed_voxels, 0u);
  std::vector<std::size_t> observed;
  for (std::size_t p = 0; p < source.size(); ++p) {
    ASSERT_TRUE(session.addFrame(frameAt(source, p)));
    observed.push_back(session.snapshot().stats().observed_voxels);
  }
  ASSERT_TRUE(session.finish());
  const map::VoxelMap final_snapshot = session.snapshot();
  EXPECT_EQ(map::serializeMap(final_snapshot), map::serializeMap(session.map()));
  // The integration of frame k may still run when the snapshot after adding it is taken: the
  // snapshot holds frames 0..k-1 at least, never more than the finished map.
  for (std::size_t k = 1; k < observed.size(); ++k) EXPECT_GE(observed[k], observed[k - 1]);
  EXPECT_LE(observed.back(), session.map().stats().observed_voxels);
  EXPECT_GT(observed[1], 0u);
}

TEST(MappingSession, FirstErrorStopsTheRunAndKeepsTheFramesBeforeIt) {
  const auto source = test::smallOfficeSource(4);
  SessionOptions options = sessionOptions();
  MappingSession session(map::VoxelMap(mapOptions()), options);
  ASSERT_TRUE(session.addFrame(frameAt(source, 0)));
  ASSERT_TRUE(session.addFrame(frameAt(source, 1)));
  Frame jump = frameAt(source, 2);
  jump.T_W_S.translation() += Eigen::Vector3d(1000.0, 0.0, 0.0);  // a 1 km pose jump
  const Status failed = session.addFrame(std::move(jump));
  ASSERT_FALSE(failed);
  EXPECT_NE(failed.error().message.find("frame 2: the sensor moved"), std::string::npos)
      << failed.error().message;
  const Status later = session.addFrame(frameAt(source, 3));
  ASSERT_FALSE(later);
  EXPECT_EQ(later.error().message, failed.error().message);
  auto stats = session.finish();
  ASSERT_FALSE(stats);
  EXPECT_EQ(stats.error().message, failed.error().message);

  MappingSession two(map::VoxelMap(mapOptions()), options);
  ASSERT_TRUE(two.addFrame(frameAt(source, 0)));
  ASSERT_TRUE(two.addFrame(frameAt(source, 1)));
  ASSERT_TRUE(two.finish());
  EXPECT_EQ(map::serializeMap(session.map()), map::serializeMap(two.map()));
}

TEST(MappingSession, RealtimeWithoutDropsEqualsOfflineGeometry) {
  const auto source = test::smallOfficeSource(10);
  SessionOptions options;
  options.cloud.max_depth_m = 10.0;
  options.realtime = true;
  options.drop_when_full = false;
  options.queue_capacity = 2;
  MappingSession live(map::VoxelMap(mapOptions()), options);
  ASSERT_TRUE(live.realtime());
  for (std::size_t p = 0; p < source.size(); ++p) ASSERT_TRUE(live.addFrame(frameAt(source, p)));
  auto stats = live.finish();
  ASSERT_TRUE(stats) << stats.error().message;
  EXPECT_TRUE(stats->realtime);
  EXPECT_EQ(stats->live.frames_offered, 10u);
  EXPECT_EQ(stats->live.frames_dropped, 0u);
  EXPECT_EQ(stats->frames_integrated, 10u);
  EXPECT_EQ(map::serializeMap(live.map()), map::serializeMap(sequentialMap(source, options)));
}

TEST(MappingSession, FromConfigCheckpointsAndWritesTheRunsOutputs) {
  const auto source = test::smallOfficeSource(6);
  const TempDir dir;
  MapConfig config;
  config.map.resolution_m = 0.1;
  config.input.max_depth_m = 10.0;
  config.perception.enabled = false;
  config.checkpoint.every_frames = 4;
  config.output.ply = false;
  config.output.octomap = false;
  config.output.mesh = MeshFormat::kNone;
  config.output.render_map = false;
  SessionSetup setup;
  setup.output_dir = dir.path;
  setup.dataset = "synthetic:office:6";
  std::string warning;
  auto session = MappingSession::create(config, std::move(setup), &warning);
  ASSERT_TRUE(session) << session.error().message;
  EXPECT_EQ((*session)->labeling(), nullptr);
  EXPECT_FALSE((*session)->writeOutputs(dir.path));  // before finish()
  for (std::size_t p = 0; p < 5; ++p) ASSERT_TRUE((*session)->addFrame(frameAt(source, p)));
  // The checkpoint after 4 frames names the next position and the run's config.
  auto checkpoint = readCheckpoint(dir.path);
  ASSERT_TRUE(checkpoint) << checkpoint.error().message;
  EXPECT_EQ(checkpoint->first.next_position, 4u);
  EXPECT_EQ(checkpoint->first.dataset, "synthetic:office:6");
  EXPECT_EQ(checkpoint->first.config_yaml, mapConfigToYaml(config));
  ASSERT_TRUE((*session)->addFrame(frameAt(source, 5)));
  ASSERT_TRUE((*session)->finish());
  auto outputs = (*session)->writeOutputs(dir.path);
  ASSERT_TRUE(outputs) << outputs.error().message;
  EXPECT_TRUE(fs::exists(dir.path / "map.smap"));
  EXPECT_TRUE(fs::exists(dir.path / "config.yaml"));
  EXPECT_FALSE(fs::exists(dir.path / kCheckpointFile));
  auto loaded = map::loadMap(dir.path / "map.smap");
  ASSERT_TRUE(loaded) << loaded.error().message;
  EXPECT_EQ(map::serializeMap(*loaded), map::serializeMap((*session)->map()));

  // Resumed from the checkpoint's map at position 4, the remaining frames give the same map.
  MapConfig resumed_config = config;
  resumed_config.checkpoint.every_frames = 0;
  SessionSetup resume;
  resume.resume_map = std::move(checkpoint->second);
  resume.first_position = 4;
  auto resumed = MappingSession::create(resumed_config, std::move(resume));
  ASSERT_TRUE(resumed) << resumed.error().message;
  ASSERT_TRUE((*resumed)->addFrame(frameAt(source, 4)));
  ASSERT_TRUE((*resumed)->addFrame(frameAt(source, 5)));
  ASSERT_TRUE((*resumed)->finish());
  EXPECT_EQ(map::serializeMap((*resumed)->map()), map::serializeMap((*session)->map()));
}

TEST(MappingSession, BadConfigAndMismatchedResumeAreErrors) {
  MapConfig config;
  config.map.resolution_m = -1.0;
  auto bad = MappingSession::create(config);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("resolution"), std::string::npos) << bad.error().message;

  MapConfig ok;
  ok.perception.enabled = false;
  ok.map.resolution_m = 0.05;
  SessionSetup setup;
  setup.resume_map = map::VoxelMap(mapOptions());  // 0.1 m
  auto mismatched = MappingSession::create(ok, std::move(setup));
  ASSERT_FALSE(mismatched);
  EXPECT_NE(mismatched.error().message.find("resolution of 0.1 m"), std::string::npos)
      << mismatched.error().message;
}

// Offline with a staged labeler, the network of frame k + 1 runs in addFrame while frame k's CRF,
// point labels and integration run on the session's thread; the map must be the one of the
// stages one after the other, byte for byte, on real frames with the real network and CRF.
TEST(MappingSession, OverlappedNetworkAndCrfGiveTheSequentialMap) {
  SONOMAP_REQUIRE_SHARED(dataset, "data/7scenes-redkitchen");
  SONOMAP_REQUIRE_SHARED(models_dir, "models");
  auto source = io::SevenScenesSource::open(dataset);
  ASSERT_TRUE(source) << source.error().message;
  MapConfig::Perception perception;  // the default model, prior and CRF
  auto labeling = PerceptionLabeling::create(perception, nullptr, {models_dir});
  ASSERT_TRUE(labeling && *labeling) << (labeling ? "no model" : labeling.error().message);
  map::MapOptions map_options;
  map_options.resolution_m = 0.05;
  const auto run = [&](bool staged) {
    SessionOptions options;
    if (staged) {
      options.staged_labeler = (*labeling)->stagedLabeler();
    } else {
      options.labeler = (*labeling)->labeler();
    }
    MappingSession session(map::VoxelMap(map_options), options);
    for (std::size_t p = 0; p < 4; ++p) EXPECT_TRUE(session.addFrame(frameAt(**source, p * 20)));
    auto stats = session.finish();
    EXPECT_TRUE(stats) << stats.error().message;
    return map::serializeMap(session.map());
  };
  const std::size_t frames_before = (*labeling)->frames();
  const std::string sequential = run(false);
  const std::string overlapped = run(true);
  EXPECT_EQ((*labeling)->frames(), frames_before + 8);  // both labelled every frame
  EXPECT_EQ(overlapped, sequential);
  // Labels reached the map (the comparison is not between two unlabelled maps).
  auto m = map::deserializeMap(overlapped, "overlapped");
  ASSERT_TRUE(m) << m.error().message;
  std::size_t labelled = 0;
  m->forEachOccupied(
      [&](const map::VoxelView& v) { labelled += v.material() != kUnknownLabel ? 1 : 0; });
  EXPECT_GT(labelled, 1000u);
}

}  // namespace
}  // namespace sonomap::pipeline
