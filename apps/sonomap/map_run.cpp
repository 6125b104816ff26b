#include "map_run.hpp"

#include <cstdio>
#include <fstream>
#include <string>

namespace sonomap::app {

Expected<std::shared_ptr<PerceptionLabeling>> createLabeling(
    const pipeline::MapConfig::Perception& config, const std::string& command) {
  std::string warning;
  auto labeling = PerceptionLabeling::create(config, &warning);
  if (!warning.empty()) std::fprintf(stderr, "%s: warning: %s\n", command.c_str(), warning.c_str());
  return labeling;
}

std::size_t peakResidentBytes() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stoull(line.substr(6)) * 1024;  // kB
  }
  return 0;
}

}  // namespace sonomap::app
