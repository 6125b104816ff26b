#include "sonomap/pipeline/checkpoint.hpp"

#include <signal.h>

#include <cerrno>

#include <fstream>
#include <regex>
#include <sstream>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "sonomap/core/atomic_file.hpp"
#include "sonomap/map/map_file.hpp"

namespace sonomap::pipeline {
namespace {

bool isCheckpointMap(const std::string& name) {
  return name.starts_with("checkpoint-") && name.ends_with(".smap");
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
  static const std::regex kTemporary(R"(\..+\.tmp\.(\d{1,9})\.\d+)");
  std::size_t removed = 0;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    std::smatch match;
    if (!std::regex_match(name, match, kTemporary)) continue;
    const long pid = std::stol(match[1].str());
    // A live writer (kill(pid, 0) succeeds or is denied) keeps its file.
    if (pid > 0 && (::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM)) {
      continue;
    }
    if (std::filesystem::remove(entry.path(), ec)) ++removed;
  }
  return removed;
}

}  // namespace sonomap::pipeline
