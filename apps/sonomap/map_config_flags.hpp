#pragma once
// The command-line flags of a mapping run's config (MapConfig), shared by `sonomap map` and
// `sonomap eval labels`: each flag overrides its YAML key only when given.

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "sonomap/pipeline/map_config.hpp"

namespace sonomap::app {

struct ConfigFlags {
  std::string config_path;  ///< --config file.yaml; empty: none
  /// Flags that override the config, applied only when given on the command line.
  std::vector<std::function<void(pipeline::MapConfig&)>> overrides;
};

/// Adds --config and every MapConfig flag (--frames, --resolution, --model, --no-crf,
/// --label-source, ...) to `cmd`, bound to `flags` (which must outlive the parse).
void addMapConfigOptions(CLI::App* cmd, ConfigFlags& flags);

/// `base` (or the --config file when given), then the flags given; validated (fails on error).
[[nodiscard]] pipeline::MapConfig effectiveConfig(const ConfigFlags& flags,
                                                  const pipeline::MapConfig& base = {});

}  // namespace sonomap::app
