#include "sonomap/pipeline/checkpoint.hpp"

#include <signal.h>

#include <cerrno>

#include <algorithm>
#include <fstream>
#include <optional>
#include <sstream>
#include <string_view>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "sonomap/core/atomic_file.hpp"
#include "sonomap/map/map_file.hpp"

namespace sonomap::pipeline {
namespace {

bool isCheckpointMap(const std::string& name) {
  return name.starts_with("checkpoint-") && name.ends_with(".smap");
}

bool allDigits(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// The writer's pid of a writeFileAtomically temporary, ".<name>.tmp.<pid>.<n>"; nullopt for any
// other name.
std::optional<long> temporaryWriterPid(std::string_view name) {
  if (name.size() < 2 || name[0] != '.') return std::nullopt;
  const std::size_t last_dot = name.rfind('.');
  if (last_dot == std::string_view::npos || !allDigits(name.substr(last_dot + 1))) {
    return std::nullopt;
  }
  const std::size_t pid_dot = name.rfind('.', last_dot - 1);
  if (pid_dot == std::string_view::npos || pid_dot < 5) return std::nullopt;
  const std::string_view pid = name.substr(pid_dot + 1, last_dot - pid_dot - 1);
  if (!allDigits(pid) || pid.size() > 9) return std::nullopt;
  if (name.substr(pid_dot - 4, 4) != ".tmp" || pid_dot - 4 < 2) return std::nullopt;
  return std::stol(std::string(pid));
}

}  // namespace

Status writeCheckpoint(const std::filesystem::path& dir, const map::VoxelMap& map,
                       CheckpointInfo info) {
  info.map_file = fmt::format("checkpoint-{:06d}.smap", info.next_position);
  if (Status s = map::saveMap(map, dir / info.map_file); !s) return s;
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "next_position" << YAML::Value << info.next_position;
  out << YAML::Key << "map" << YAML::Value << info.map_file;
  out << YAML::Key << "dataset" << YAML::Value << YAML::DoubleQuoted << info.dataset;
  out << YAML::Key << "config" << YAML::Value << YAML::Literal << info.config_yaml;
  out << YAML::EndMap;
  const std::string text = std::string(out.c_str()) + "\n";
  if (Status s = writeFileAtomically(dir / kCheckpointFile,
                                     [&text](std::ostream& o) -> Status {
                                       o << text;
                                       return {};
                                     });
      !s) {
    return s;
  }
  // Only now may older maps go: checkpoint.yaml no longer names them.
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (isCheckpointMap(name) && name != info.map_file) std::filesystem::remove(entry.path(), ec);
  }
  return {};
}

Expected<std::pair<CheckpointInfo, map::VoxelMap>> readCheckpoint(
    const std::filesystem::path& dir) {
  const std::filesystem::path path = dir / kCheckpointFile;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return makeError("{}: no checkpoint to resume from (cannot open the file)", path.string());
  }
  std::ostringstream text;
  text << in.rdbuf();
  CheckpointInfo info;
  try {
    const YAML::Node root = YAML::Load(text.str());
    if (!root.IsMap()) return makeError("{}: not a checkpoint (expected a map)", path.string());
    for (const char* key : {"next_position", "map", "dataset", "config"}) {
      if (!root[key]) return makeError("{}: missing key '{}'", path.string(), key);
    }
    info.next_position = root["next_position"].as<std::size_t>();
    info.map_file = root["map"].as<std::string>();
    info.dataset = root["dataset"].as<std::string>();
    info.config_yaml = root["config"].as<std::string>();
  } catch (const YAML::Exception& e) {
    return makeError("{}:{}: invalid checkpoint: {}", path.string(), e.mark.line + 1, e.msg);
  }
  if (!isCheckpointMap(info.map_file) || info.map_file.find('/') != std::string::npos) {
    return makeError("{}: map '{}' is not a checkpoint map name", path.string(), info.map_file);
  }
  auto m = map::loadMap(dir / info.map_file);
  if (!m) return makeError("{}: {}", path.string(), m.error().message);
  return std::pair<CheckpointInfo, map::VoxelMap>{std::move(info), std::move(*m)};
}

void removeCheckpoint(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::remove(dir / kCheckpointFile, ec);
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (isCheckpointMap(entry.path().filename().string())) {
      std::filesystem::remove(entry.path(), ec);
    }
  }
}

std::size_t removeStaleTemporaries(const std::filesystem::path& dir) {
  std::size_t removed = 0;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    const auto pid = temporaryWriterPid(name);
    if (!pid) continue;
    // A live writer (kill(pid, 0) succeeds or is denied) keeps its file.
    if (*pid > 0 && (::kill(static_cast<pid_t>(*pid), 0) == 0 || errno == EPERM)) continue;
    if (std::filesystem::remove(entry.path(), ec)) ++removed;
  }
  return removed;
}

}  // namespace sonomap::pipeline
