// sonomap: acoustic material mapping from RGB-D streams.

#include <CLI/CLI.hpp>

#include <cstdlib>
#include <filesystem>
#include <system_error>

#include "command.hpp"

namespace {
/// An installed tool (<prefix>/bin/sonomap) reads the data files installed beside it,
/// <prefix>/share/sonomap, not the source tree it was built from; $SONOMAP_DATA still wins.
void useInstalledDataFolder() {
  if (const char* env = std::getenv("SONOMAP_DATA"); env != nullptr && *env != '\0') return;
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return;
  const auto data = exe.parent_path().parent_path() / "share" / "sonomap";
  if (std::filesystem::is_regular_file(data / "materials" / "materials.json", ec)) {
    ::setenv("SONOMAP_DATA", data.c_str(), 1);
  }
}
}  // namespace

int main(int argc, char** argv) {
  useInstalledDataFolder();
  CLI::App app{"sonomap: 3-D occupancy maps with acoustic materials from RGB-D data"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "sonomap 0.1.0");
  // Each subcommand family registers itself here (declared in command.hpp).
  CLI::App& bench = *app.add_subcommand(
      "bench", "Benchmarks against real baselines (last line: one JSON object)");
  bench.require_subcommand(1);
  sonomap::app::registerMapCommands(app);
  sonomap::app::registerMappingBench(bench);
  sonomap::app::registerDemoCommand(app);
  sonomap::app::registerModelsCommands(app);
  sonomap::app::registerCrfCommands(app);
  sonomap::app::registerSegmentCommands(app);
  sonomap::app::registerPerceptionBench(bench);
  sonomap::app::registerAcousticsCommands(app);
  sonomap::app::registerAcousticsBench(bench);
  sonomap::app::registerPipelineBench(bench);
  sonomap::app::registerRenderCommands(app);
  sonomap::app::registerViewCommand(app);
  sonomap::app::registerEvalCommands(app);
  sonomap::app::registerSimulateCommand(app);
  sonomap::app::registerSimulateBench(bench);
  sonomap::app::registerTraceCommand(app);
  sonomap::app::registerBagCommand(app);
  sonomap::app::registerConfigCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // CLI11 prints its message (or the help / version text). A command's own exit code travels in
    // CLI::RuntimeError (app::fail: 1; `models fetch`: the script's) and is kept; --help and
    // --version exit 0; every parse error (unknown option, missing argument, bad value) exits 1,
    // the documented code, not CLI11's own (105, 106, ...).
    const int code = app.exit(e);
    if (dynamic_cast<const CLI::RuntimeError*>(&e) != nullptr) return code;
    return code == 0 ? 0 : 1;
  }
  return 0;
}
