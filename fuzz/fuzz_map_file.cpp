// libFuzzer target: the .smap reader (map::deserializeMap). Each input is read twice: as is
// (exercising the magic, version, size and checksum checks) and with both CRC-32 fields patched
// to match, so that mutations reach the block decoder behind the checksums.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "crc32.hpp"  // src/map
#include "sonomap/map/map_file.hpp"

namespace {

constexpr std::size_t kHeaderBytes = 76;   // up to and including the block count
constexpr std::size_t kTrailerBytes = 12;  // payload CRC + "SMAPEND\0"

void exercise(std::string_view bytes) {
  auto map = sonomap::map::deserializeMap(bytes, "fuzz.smap");
  if (!map) {
    // Every rejection must carry a message naming the input.
    if (map.error().message.rfind("fuzz.smap: ", 0) != 0) __builtin_trap();
    return;
  }
  // An accepted map must survive the queries the CLI runs and a write / read round trip.
  (void)map->stats();
  (void)map->occupiedBounds();
  std::size_t n = 0;
  map->forEachObserved([&](const sonomap::map::VoxelView& v) { n += v.material() != 255; });
  const std::string again = sonomap::map::serializeMap(*map);
  auto reread = sonomap::map::deserializeMap(again, "fuzz-roundtrip.smap");
  if (!reread) __builtin_trap();
  if (sonomap::map::serializeMap(*reread) != again) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view raw(reinterpret_cast<const char*>(data), size);
  exercise(raw);
  if (size >= kHeaderBytes + 4 + kTrailerBytes) {
    std::string fixed(raw);
    const std::uint32_t header_crc =
        sonomap::map::crc32(std::string_view(fixed).substr(0, kHeaderBytes));
    std::memcpy(fixed.data() + kHeaderBytes, &header_crc, 4);
    const std::size_t payload_start = kHeaderBytes + 4;
    const std::size_t payload_size = size - payload_start - kTrailerBytes;
    const std::uint32_t payload_crc =
        sonomap::map::crc32(std::string_view(fixed).substr(payload_start, payload_size));
    std::memcpy(fixed.data() + payload_start + payload_size, &payload_crc, 4);
    std::memcpy(fixed.data() + size - 8, "SMAPEND", 8);
    exercise(fixed);
  }
  return 0;
}
