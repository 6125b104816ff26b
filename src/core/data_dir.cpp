#include "sonomap/core/data_dir.hpp"

#include <cstdlib>

namespace sonomap {

std::filesystem::path dataDir() {
  if (const char* env = std::getenv("SONOMAP_DATA"); env != nullptr && *env != '\0') return env;
  return builtinDataDir();
}

}  // namespace sonomap
