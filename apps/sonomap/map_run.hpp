#pragma once
// The parts of a mapping run that the CLI's commands share beyond the library's
// (pipeline/perception_labeling.hpp, pipeline/map_outputs.hpp).

#include <cstddef>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "sonomap/pipeline/map_config.hpp"
#include "sonomap/pipeline/map_outputs.hpp"
#include "sonomap/pipeline/perception_labeling.hpp"

namespace sonomap::app {

using pipeline::mapOutputNames;
using pipeline::MapOutputs;
using pipeline::PerceptionLabeling;
using pipeline::sceneUp;
using pipeline::writeMapOutputs;

/// PerceptionLabeling::create with the CLI's search folders; a warning (default model missing)
/// goes to stderr as "<command>: warning: ...".
[[nodiscard]] Expected<std::shared_ptr<PerceptionLabeling>> createLabeling(
    const pipeline::MapConfig::Perception& config, const std::string& command);

/// Peak resident memory of this process (VmHWM), bytes; 0 if unknown.
[[nodiscard]] std::size_t peakResidentBytes();

}  // namespace sonomap::app
