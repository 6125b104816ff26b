#include "map_config_flags.hpp"

#include <memory>
#include <type_traits>
#include <utility>
#include <variant>

#include <fmt/format.h>

#include "command.hpp"
#include "sonomap/pipeline/map_options.hpp"

namespace sonomap::app {
namespace {

using pipeline::MapConfig;
using pipeline::MapOption;

// The CLI's help for an option: its one description, and the YAML key it sets.
std::string helpOf(const MapOption& option, std::string_view value) {
  std::string help(option.description);
  if (const std::string hint = option.rangeHint(); !hint.empty()) help += "; " + hint;
  return fmt::format("{} [{}{}]", help, option.name(), value);
}

// Adds the flags of one option: `--flag value` overrides the config when given; a true/false
// option gets a flag for true and/or one for false instead.
void addFlags(CLI::App* cmd, ConfigFlags& args, const MapOption& option) {
  const std::string name(option.flag);
  std::visit(
      [&](const auto& access) {
        using A = std::decay_t<decltype(access)>;
        if constexpr (std::is_same_v<A, pipeline::ChoiceField>) {
          auto text = std::make_shared<std::string>(access.get(MapConfig{}));
          CLI::Option* opt = cmd->add_option(name, *text, helpOf(option, ""))
                                 ->check(CLI::IsMember(access.names))
                                 ->capture_default_str();
          args.overrides.push_back([opt, text, set = access.set](MapConfig& c) {
            if (opt->count() > 0) (void)set(c, *text);  // IsMember checked the name
          });
        } else {
          using T = std::decay_t<decltype(access(std::declval<MapConfig&>()))>;
          if constexpr (std::is_same_v<T, bool>) {
            for (const auto& [flag, to] :
                 {std::pair{option.flag, true}, {option.off_flag, false}}) {
              if (flag.empty()) continue;
              const std::string help =
                  to ? helpOf(option, ": true") : "Turn off: " + helpOf(option, ": false");
              CLI::Option* opt = cmd->add_flag(std::string(flag), help);
              args.overrides.push_back([opt, access, to](MapConfig& c) {
                if (opt->count() > 0) access(c) = to;
              });
            }
          } else {
            MapConfig defaults;
            auto value = std::make_shared<T>(access(defaults));
            CLI::Option* opt =
                cmd->add_option(name, *value, helpOf(option, ""))->capture_default_str();
            if constexpr (requires { value->push_back(value->front()); }) opt->delimiter(',');
            args.overrides.push_back([opt, value, access](MapConfig& c) {
              if (opt->count() > 0) access(c) = *value;
            });
          }
        }
      },
      option.access);
}

}  // namespace

MapConfig effectiveConfig(const ConfigFlags& flags, const MapConfig& base) {
  MapConfig config = base;
  if (!flags.config_path.empty()) config = orFail(pipeline::loadMapConfig(flags.config_path));
  for (const auto& apply : flags.overrides) apply(config);
  if (Status s = config.validate(); !s) fail(s.error());
  return config;
}

void addMapConfigOptions(CLI::App* cmd, ConfigFlags& a) {
  cmd->add_option("--config", a.config_path,
                  "YAML config (config/example.yaml lists every key); flags override it")
      ->check(CLI::ExistingFile);
  for (const MapOption& option : pipeline::mapOptions()) {
    if (!option.flag.empty() || !option.off_flag.empty()) addFlags(cmd, a, option);
  }
  // Shortcuts for one value of an option.
  const std::string exact_help = "Same as --rays exact";
  CLI::Option* exact = cmd->add_flag("--exact-rays", exact_help);
  exact->excludes(cmd->get_option("--rays"));  // both given: which wins would be a guess
  a.overrides.push_back([exact](MapConfig& c) {
    if (exact->count() > 0) c.map.rays = pipeline::RayMode::kExact;
  });
  const std::string lab_help = "Same as --crf-mode lab";
  CLI::Option* lab = cmd->add_flag("--lab", lab_help);
  a.overrides.push_back([lab](MapConfig& c) {
    if (lab->count() > 0) c.perception.crf_mode = pipeline::CrfMode::kLab;
  });
}

}  // namespace sonomap::app
