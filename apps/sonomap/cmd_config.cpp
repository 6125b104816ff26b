// `sonomap config`: the options of a mapping run from the one table that defines them
// (pipeline/map_options.hpp): an example config with every key, its default and what it means,
// the tables of docs/config.md, or a config file checked and shown with every key.

#include <cstdio>
#include <memory>
#include <string>

#include "command.hpp"
#include "sonomap/pipeline/map_config.hpp"
#include "sonomap/pipeline/map_options.hpp"

namespace sonomap::app {

void registerConfigCommand(CLI::App& app) {
  struct Args {
    std::string check;
    bool markdown = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "config",
      "Print every option of `sonomap map` as YAML with its default and description "
      "(config/example.yaml), or check a config file");
  cmd->add_option("--check", args->check,
                  "Read this YAML config, report its first problem (the line and the key) or "
                  "print the full config it gives");
  cmd->add_flag("--markdown", args->markdown,
                "The option tables as Markdown (docs/config.md) instead of YAML");
  cmd->callback([args] {
    if (!args->check.empty() && args->markdown) {
      fail(makeError("--check and --markdown exclude each other"));
    }
    std::string text;
    if (!args->check.empty()) {
      text = pipeline::mapConfigToYaml(orFail(pipeline::loadMapConfig(args->check)));
    } else {
      text = args->markdown ? pipeline::mapOptionsMarkdown() : pipeline::mapConfigExampleYaml();
    }
    std::fputs(text.c_str(), stdout);
  });
}

}  // namespace sonomap::app
