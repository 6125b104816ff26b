// Maps one synthetic scan of a wall with the installed sonomap libraries and reads the installed
// data files (material database, label mapping, a config): exit 0 and one line "consumer ok ...".
#include <cstdio>
#include <filesystem>

#include "sonomap/acoustics/material_database.hpp"
#include "sonomap/core/data_dir.hpp"
#include "sonomap/io/frame_source.hpp"
#include "sonomap/map/voxel_map.hpp"
#include "sonomap/perception/label_mapping.hpp"
#include "sonomap/pipeline/map_config.hpp"
#include "sonomap/pipeline/mapping_session.hpp"

namespace {
int fail(const char* what) {
  std::fprintf(stderr, "consumer: %s\n", what);
  return 1;
}
}  // namespace

int main() {
  using namespace sonomap;
  if (std::filesystem::path(dataDir()) != std::filesystem::path(CONSUMER_DATA_DIR)) {
    std::fprintf(stderr, "consumer: data dir %s, package says %s\n", dataDir().c_str(),
                 CONSUMER_DATA_DIR);
    return 1;
  }
  // A 1 m x 1 m wall 2 m in front of the sensor, every point labelled wall.
  PointCloud cloud_W;
  for (int i = 0; i < 20; ++i) {
    for (int j = 0; j < 20; ++j) {
      cloud_W.points.emplace_back(-0.5f + 0.05f * i, -0.5f + 0.05f * j, 2.0f);
      cloud_W.categories.push_back(0);
    }
  }
  map::VoxelMap map;
  map.integrateScan(Eigen::Vector3f::Zero(), cloud_W);
  const auto key = map.keyOf(Eigen::Vector3d(0.0, 0.0, 2.0));
  if (map.occupancyAt(key) != map::Occupancy::kOccupied) return fail("wall voxel not occupied");
  if (map.occupancyAt(Eigen::Vector3d(0.0, 0.0, 1.0)) != map::Occupancy::kFree) {
    return fail("voxel between sensor and wall not free");
  }
  const auto voxel = map.voxel(key);
  if (!voxel || voxel->material() != 0) return fail("wall voxel has no wall material");

  auto database = acoustics::MaterialDatabase::loadDefault();
  if (!database) return fail(database.error().message.c_str());
  auto mapping = perception::loadLabelMappingFor("ade20k", 32);
  if (!mapping) return fail(mapping.error().message.c_str());
  if (mapping->categoryOf(1) != 0) return fail("ADE20K class 1 (wall) is not category wall");
  auto config = pipeline::parseMapConfig("map:\n  resolution_m: 0.02\n", "inline");
  if (!config) return fail(config.error().message.c_str());
  if (config->map.resolution_m != 0.02) return fail("config value not read");

  std::size_t occupied = 0;
  map.forEachOccupied([&](const map::VoxelView&) { ++occupied; });

  // Frames in, material map out: a mapping session over three frames of the synthetic office
  // (ground-truth labels, no network), as a robot program would feed its camera's frames.
  auto source = io::openDataset("synthetic:office:3");
  if (!source) return fail(source.error().message.c_str());
  pipeline::MapConfig run = *config;
  run.perception.enabled = false;
  auto session = pipeline::MappingSession::create(run);
  if (!session) return fail(session.error().message.c_str());
  for (std::size_t p = 0; p < (*source)->size(); ++p) {
    auto frame = (*source)->read(p);
    if (!frame) return fail(frame.error().message.c_str());
    if (const Status s = (*session)->addFrame(std::move(*frame)); !s) {
      return fail(s.error().message.c_str());
    }
  }
  const auto stats = (*session)->finish();
  if (!stats) return fail(stats.error().message.c_str());
  std::size_t session_occupied = 0, with_material = 0;
  (*session)->map().forEachOccupied([&](const map::VoxelView& v) {
    ++session_occupied;
    if (v.material() != kUnknownLabel) ++with_material;
  });
  if (stats->frames_integrated != 3 || with_material * 2 < session_occupied) {
    return fail("session: frames not integrated or voxels without material");
  }
  std::printf(
      "consumer ok: data %s, %zu occupied voxels, %zu materials; session: %zu frames, %zu "
      "occupied voxels\n",
      dataDir().c_str(), occupied, database->materials().size(), stats->frames_integrated,
      session_occupied);
  return 0;
}
