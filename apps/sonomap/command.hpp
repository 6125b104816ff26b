#pragma once
// Shared plumbing for the sonomap subcommands: each cmd_*.cpp registers one subcommand.

#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "sonomap/core/error.hpp"
#include "sonomap/perception/model_manifest.hpp"
#include "sonomap/pipeline/geometry_mapping.hpp"

namespace sonomap::app {

/// Prints `error` as "sonomap: error: ..." and ends the subcommand with exit code 1.
[[noreturn]] void fail(const Error& error);

/// Unwraps an Expected or fails with its error.
template <typename T>
T orFail(Expected<T> expected) {
  if (!expected) fail(expected.error());
  return std::move(expected).value();
}
inline void orFail(const Status& status) {
  if (!status) fail(status.error());
}

/// A file a command reads or writes, with the option (or argument, as `<map>`) that named it.
struct PathArgument {
  std::string option;
  std::filesystem::path path;
};

/// True when `a` and `b` name the same file: std::filesystem::equivalent when both exist
/// (symbolic and hard links, `./` spellings), else the same normalized absolute path.
[[nodiscard]] bool sameFile(const std::filesystem::path& a, const std::filesystem::path& b);

/// Refuses, before any work, an output that would overwrite an input or another output:
/// "--report out/map.smap is the same file as the input <map> out/map.smap: refusing to
/// overwrite an input". Inputs and outputs with an empty path (options not given) are skipped, and
/// so are outputs that are character devices (/dev/null, /dev/stdout): writing them destroys
/// nothing.
[[nodiscard]] Status checkOutputsSpareInputs(const std::vector<PathArgument>& inputs,
                                             const std::vector<PathArgument>& outputs);

/// Parses "A:B" (A inclusive, B exclusive; either side may be empty) into [first, last).
using FrameRange = pipeline::FrameRange;
[[nodiscard]] Expected<FrameRange> parseFrameRange(const std::string& text);

/// Where `sonomap models fetch` installs networks (perception/model_manifest.hpp); every command
/// that loads a model searches it.
using perception::userModelsDir;

/// The CPU's model name from /proc/cpuinfo, for benchmark reports; "unknown" if not found.
[[nodiscard]] std::string cpuModelName();

// One registration function per subcommand family (defined in cmd_<name>.cpp). Benchmarks
// register under the `bench` subcommand that main.cpp creates.
void registerMapCommands(CLI::App& app);        // map, info
void registerMappingBench(CLI::App& bench);     // bench mapping
void registerDemoCommand(CLI::App& app);        // demo
void registerModelsCommands(CLI::App& app);     // models list, models fetch
void registerCrfCommands(CLI::App& app);        // crf, bench crf
void registerSegmentCommands(CLI::App& app);    // segment
void registerPerceptionBench(CLI::App& bench);  // bench perception
void registerAcousticsCommands(CLI::App& app);  // acoustics, voxelize
void registerAcousticsBench(CLI::App& bench);   // bench acoustics
void registerPipelineBench(CLI::App& bench);    // bench pipeline
void registerRenderCommands(CLI::App& app);     // render, render-frames
void registerViewCommand(CLI::App& app);        // view
void registerEvalCommands(CLI::App& app);       // eval labels
void registerSimulateCommand(CLI::App& app);    // simulate
void registerSimulateBench(CLI::App& bench);    // bench simulate
void registerTraceCommand(CLI::App& app);       // trace
void registerBagCommand(CLI::App& app);         // write-bag
void registerConfigCommand(CLI::App& app);      // config

}  // namespace sonomap::app
