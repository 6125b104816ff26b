// SONOMAP_BUILTIN_DATA_DIR is the source tree's data/ in the build tree (src/core/CMakeLists.txt);
// an installed package compiles this file into its consumer with <prefix>/share/sonomap, the
// prefix where find_package found it (cmake/sonomapConfig.cmake.in), so it never reads the source
// tree it was built from and can be installed to any prefix.
#include "sonomap/core/data_dir.hpp"

namespace sonomap {

std::filesystem::path builtinDataDir() { return SONOMAP_BUILTIN_DATA_DIR; }

}  // namespace sonomap
