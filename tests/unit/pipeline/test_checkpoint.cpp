#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "sonomap/map/map_file.hpp"
#include "sonomap/pipeline/checkpoint.hpp"

namespace sonomap::pipeline {
namespace {

namespace fs = std::filesystem;

fs::path freshDir(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("sonomap_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

map::VoxelMap smallMap(float log_odds) {
  map::VoxelMap m;
  m.setLogOdds({1, 2, 3}, log_odds);
  m.setLogOdds({-4, 0, 9}, -1.0f);
  m.addObservation({1, 2, 3}, nullptr, 3);
  return m;
}

std::vector<std::string> namesIn(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

TEST(Checkpoint, RoundTripKeepsOnlyTheNewestMap) {
  const fs::path dir = freshDir("checkpoint");
  ASSERT_TRUE(writeCheckpoint(dir, smallMap(2.0f), {10, "data/x", "map:\n  a: 1\n", ""}));
  ASSERT_TRUE(writeCheckpoint(dir, smallMap(3.0f), {20, "data/x", "map:\n  a: 1\n", ""}));
  EXPECT_EQ(namesIn(dir), (std::vector<std::string>{"checkpoint-000020.smap", "checkpoint.yaml"}));
  auto back = readCheckpoint(dir);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->first.next_position, 20u);
  EXPECT_EQ(back->first.dataset, "data/x");
  EXPECT_EQ(back->first.config_yaml, "map:\n  a: 1\n");
  EXPECT_EQ(map::serializeMap(back->second), map::serializeMap(smallMap(3.0f)));
  removeCheckpoint(dir);
  EXPECT_TRUE(namesIn(dir).empty());
  fs::remove_all(dir);
}

TEST(Checkpoint, MissingOrCorruptCheckpointsAreNamed) {
  const fs::path dir = freshDir("checkpoint_bad");
  auto none = readCheckpoint(dir);
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message.find("checkpoint.yaml: no checkpoint to resume from"),
            std::string::npos);
  ASSERT_TRUE(writeCheckpoint(dir, smallMap(2.0f), {7, "d", "c", ""}));
  {  // the map it names is truncated
    const fs::path map_path = dir / "checkpoint-000007.smap";
    const auto size = fs::file_size(map_path);
    fs::resize_file(map_path, size - 5);
  }
  auto truncated = readCheckpoint(dir);
  ASSERT_FALSE(truncated);
  EXPECT_NE(truncated.error().message.find("checkpoint-000007.smap"), std::string::npos)
      << truncated.error().message;
  {
    std::ofstream(dir / "checkpoint.yaml") << "next_position: 3\nmap: ../../etc/passwd\n"
                                              "dataset: d\nconfig: c\n";
  }
  auto escaped = readCheckpoint(dir);
  ASSERT_FALSE(escaped);
  EXPECT_NE(escaped.error().message.find("is not a checkpoint map name"), std::string::npos);
  { std::ofstream(dir / "checkpoint.yaml") << "next_position: 3\n"; }
  auto partial = readCheckpoint(dir);
  ASSERT_FALSE(partial);
  EXPECT_NE(partial.error().message.find("missing key 'map'"), std::string::npos);
  fs::remove_all(dir);
}

TEST(Checkpoint, StaleTemporariesOfDeadProcessesAreRemoved) {
  const fs::path dir = freshDir("stale");
  // pid 999999999 cannot exist (above pid_max); our own pid is alive.
  std::ofstream(dir / ".map.smap.tmp.999999999.0") << "partial";
  std::ofstream(dir / (".map.ply.tmp." + std::to_string(::getpid()) + ".3")) << "in progress";
  std::ofstream(dir / "map.smap") << "final";
  EXPECT_EQ(removeStaleTemporaries(dir), 1u);
  EXPECT_EQ(namesIn(dir), (std::vector<std::string>{
                              ".map.ply.tmp." + std::to_string(::getpid()) + ".3", "map.smap"}));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace sonomap::pipeline
