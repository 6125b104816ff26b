#pragma once

#include <filesystem>

namespace sonomap {

/// The folder of sonomap's data files (material database, label maps, model manifests):
/// $SONOMAP_DATA when set, else where this build keeps them: the source tree's data/ for a build
/// tree, <install prefix>/share/sonomap for an installed package (`cmake --install`).
[[nodiscard]] std::filesystem::path dataDir();

/// Where this build keeps the data files, without the $SONOMAP_DATA override. Defined by one of
/// two tiny libraries: the build tree's (source data/) or the installed package's (the prefix).
[[nodiscard]] std::filesystem::path builtinDataDir();

}  // namespace sonomap
