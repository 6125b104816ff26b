// libFuzzer target: the YAML config loader (pipeline::parseMapConfig).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "sonomap/pipeline/map_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto config = sonomap::pipeline::parseMapConfig(text, "fuzz.yaml");
  if (!config) {
    if (config.error().message.rfind("fuzz.yaml", 0) != 0) __builtin_trap();
    return 0;
  }
  // An accepted config is valid and survives a YAML round trip.
  if (!config->validate()) __builtin_trap();
  auto again = sonomap::pipeline::parseMapConfig(sonomap::pipeline::mapConfigToYaml(*config),
                                                 "fuzz-roundtrip.yaml");
  if (!again) __builtin_trap();
  return 0;
}
