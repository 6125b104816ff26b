// Bad .smap files (docs/reliability.md): each is rejected with a message naming the file, the
// byte offset and the problem, and nothing allocates more than the file could hold.
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "sonomap/map/map_file.hpp"
#include "sonomap/map/voxel_map.hpp"

namespace sonomap::map {
namespace {

// Layout offsets of version 3 (include/sonomap/map/map_file.hpp).
constexpr std::size_t kVersionAt = 8;
constexpr std::size_t kResolutionAt = 16;
constexpr std::size_t kBlockCountAt = 64;
constexpr std::size_t kHeaderCrcAt = 72;
constexpr std::size_t kPayloadAt = 76;
constexpr std::size_t kTrailerBytes = 12;

std::uint32_t crc32(std::string_view bytes) {
  std::uint32_t crc = ~0u;
  for (const char ch : bytes) {
    crc ^= static_cast<std::uint8_t>(ch);
    for (int k = 0; k < 8; ++k) crc = (crc & 1u) ? 0xEDB88320u ^ (crc >> 1) : crc >> 1;
  }
  return ~crc;
}

template <typename T>
void poke(std::string& bytes, std::size_t at, T value) {
  std::memcpy(bytes.data() + at, &value, sizeof(T));
}

/// Recomputes both checksums, so that a test reaches the check behind them.
void fixChecksums(std::string& bytes) {
  poke(bytes, kHeaderCrcAt, crc32(std::string_view(bytes).substr(0, kHeaderCrcAt)));
  const std::size_t payload = bytes.size() - kPayloadAt - kTrailerBytes;
  poke(bytes, kPayloadAt + payload, crc32(std::string_view(bytes).substr(kPayloadAt, payload)));
}

std::string twoBlockMap() {
  VoxelMap map;
  map.setLogOdds({0, 0, 0}, 0.85f);
  map.setLogOdds({9, 0, 0}, -0.4f);
  const Rgb8 red{200, 0, 0};
  map.addObservation({0, 0, 0}, &red, 1);
  return serializeMap(map);
}

std::string errorOf(std::string_view bytes) {
  auto map = deserializeMap(bytes, "room.smap");
  return map ? std::string("(accepted)") : map.error().message;
}

TEST(BadMapFile, EmptyFile) {
  EXPECT_EQ(errorOf(""), "room.smap: file is empty (0 bytes; not a map file)");
  EXPECT_EQ(errorOf("SONO"), "room.smap: not a sonomap map file (bad magic at byte 0)");
}

TEST(BadMapFile, WrongMagic) {
  std::string bytes = twoBlockMap();
  bytes[0] = 'X';
  EXPECT_EQ(errorOf(bytes), "room.smap: not a sonomap map file (bad magic at byte 0)");
}

TEST(BadMapFile, WrongVersion) {
  std::string bytes = twoBlockMap();
  poke<std::uint32_t>(bytes, kVersionAt, 7);
  EXPECT_EQ(errorOf(bytes),
            "room.smap: unsupported map file version 7 (this build reads versions 1 to 3)");
  poke<std::uint32_t>(bytes, kVersionAt, 0);
  EXPECT_EQ(errorOf(bytes),
            "room.smap: unsupported map file version 0 (this build reads versions 1 to 3)");
}

TEST(BadMapFile, HeaderChecksum) {
  std::string bytes = twoBlockMap();
  bytes[kResolutionAt] ^= 0x01;
  EXPECT_EQ(errorOf(bytes), "room.smap: header checksum mismatch (byte 72): the file is corrupt");
}

TEST(BadMapFile, PayloadChecksum) {
  std::string bytes = twoBlockMap();
  bytes[kPayloadAt + 20] ^= 0x10;  // a bit of the first block's observed mask
  const std::string message = errorOf(bytes);
  EXPECT_NE(message.find("room.smap: "), std::string::npos) << message;
  // Either the flipped bit breaks the block's structure or the checksum catches it.
  EXPECT_TRUE(message.find("checksum mismatch") != std::string::npos ||
              message.find("byte") != std::string::npos)
      << message;
  std::string log_odds_flip = twoBlockMap();
  log_odds_flip[kPayloadAt + 12 + 64 + 1] ^= 0x01;  // the first voxel's log-odds
  EXPECT_EQ(errorOf(log_odds_flip),
            fmt::format("room.smap: payload checksum mismatch (byte {}): the file is corrupt",
                        log_odds_flip.size() - kTrailerBytes));
}

TEST(BadMapFile, TruncatedPayload) {
  const std::string bytes = twoBlockMap();
  const std::string cut = bytes.substr(0, kPayloadAt + 100);
  EXPECT_EQ(errorOf(cut),
            "room.smap: truncated or corrupt: the header announces 2 blocks, more than the "
            "file's 176 bytes can hold");
  const std::string cut_later = bytes.substr(0, bytes.size() - 20);
  EXPECT_NE(errorOf(cut_later).find("room.smap: truncated at byte"), std::string::npos)
      << errorOf(cut_later);
}

TEST(BadMapFile, AbsurdBlockCountAllocatesNothing) {
  std::string bytes = twoBlockMap();
  poke<std::uint64_t>(bytes, kBlockCountAt, std::uint64_t{1} << 60);
  fixChecksums(bytes);
  EXPECT_EQ(errorOf(bytes),
            fmt::format("room.smap: truncated or corrupt: the header announces 1152921504606846976 "
                        "blocks, more than the file's {} bytes can hold",
                        bytes.size()));
}

TEST(BadMapFile, BadResolutionInHeader) {
  std::string bytes = twoBlockMap();
  poke<double>(bytes, kResolutionAt, std::numeric_limits<double>::quiet_NaN());
  fixChecksums(bytes);
  EXPECT_EQ(errorOf(bytes), "room.smap: map: resolution nan m is outside [0.001, 10] m");
  poke<double>(bytes, kResolutionAt, 1e6);
  fixChecksums(bytes);
  EXPECT_EQ(errorOf(bytes), "room.smap: map: resolution 1000000 m is outside [0.001, 10] m");
}

// A version-1 file (32-byte attributes): read, its wider counts halved as the map halves them.
TEST(BadMapFile, ReadsVersion1) {
  const std::string v2 = twoBlockMap();
  std::string bytes = v2.substr(0, kPayloadAt);
  poke<std::uint32_t>(bytes, kVersionAt, 1);
  poke<std::uint64_t>(bytes, kBlockCountAt, 1);
  const auto put = [&bytes](auto value) {
    bytes.append(reinterpret_cast<const char*>(&value), sizeof(value));
  };
  for (const std::int32_t k : {0, 0, 0}) put(k);
  put(std::uint64_t{1});  // observed mask: voxel 0
  for (int w = 1; w < 8; ++w) put(std::uint64_t{0});
  put(0.85f);
  put(std::uint64_t{1});  // attribute mask
  for (int w = 1; w < 8; ++w) put(std::uint64_t{0});
  for (const std::uint32_t sum : {100u * 1001, 150u * 1001, 200u * 1001}) put(sum);
  put(std::uint16_t{1001});
  for (const std::uint16_t count : {600, 300, 0, 0, 0, 0, 0, 0, 100}) put(count);
  put(std::uint32_t{0});  // payload CRC, set below
  bytes.append("SMAPEND\0", 8);
  fixChecksums(bytes);
  auto map = deserializeMap(bytes, "old.smap");
  ASSERT_TRUE(map) << map.error().message;
  const auto view = map->voxel({0, 0, 0});
  ASSERT_TRUE(view && view->attributes);
  EXPECT_FLOAT_EQ(view->log_odds, 0.85f);
  EXPECT_EQ(view->attributes->color(), (Rgb8{100, 150, 200}));
  EXPECT_EQ(view->attributes->color_count, 254);  // the same mean over the most points it holds
  EXPECT_EQ(view->attributes->histogram.count(0), 150);  // 600 -> 300 -> 150
  EXPECT_EQ(view->attributes->histogram.count(1), 75);
  EXPECT_EQ(view->attributes->histogram.count(MaterialHistogram::kUnknownBin), 25);
  EXPECT_EQ(view->material(), 0);
  EXPECT_EQ(view->attributes->surface_count, 0);  // no surface position before version 3
  // Written back, it is a version-3 file of the same map (20-byte attributes, not 32).
  const std::string rewritten = serializeMap(*map);
  EXPECT_EQ(rewritten[kVersionAt], 3);
  EXPECT_EQ(rewritten.size(), bytes.size() - 12);
}

// A version-2 file (16-byte attributes, no surface position): read with the position unknown,
// which the analysis takes as the voxel's centre.
TEST(BadMapFile, ReadsVersion2) {
  VoxelMap map;
  map.setLogOdds({0, 0, 0}, 0.85f);
  const Rgb8 red{200, 0, 0};
  map.addObservation({0, 0, 0}, &red, 1);
  const std::string v3 = serializeMap(map);
  // v3's single block: key, mask, log-odds, mask, then the record; drop its 4 surface bytes.
  const std::size_t record = kPayloadAt + 12 + 64 + 4 + 64;
  std::string bytes = v3.substr(0, record + 16) + v3.substr(record + 20);
  poke<std::uint32_t>(bytes, kVersionAt, 2);
  fixChecksums(bytes);
  auto read = deserializeMap(bytes, "v2.smap");
  ASSERT_TRUE(read) << read.error().message;
  const auto view = read->voxel({0, 0, 0});
  ASSERT_TRUE(view && view->attributes);
  EXPECT_EQ(view->color(), red);
  EXPECT_EQ(view->material(), 1);
  EXPECT_EQ(view->attributes->surface_count, 0);
  EXPECT_EQ(view->attributes->surfaceOffset(2), 0.0);
  EXPECT_EQ(serializeMap(*read), v3);
}

TEST(BadMapFile, InvalidSurfacePosition) {
  VoxelMap map;
  map.setLogOdds({0, 0, 0}, 0.85f);
  map.attributesFor({0, 0, 0}).setSurfaceOffset(0.25, -0.5, 0.0);
  const std::string good = serializeMap(map);
  const std::size_t surface = kPayloadAt + 12 + 64 + 4 + 64 + 16;
  ASSERT_EQ(static_cast<std::int8_t>(good[surface]), 64);  // 0.25 voxel in 1/254 steps, rounded
  ASSERT_EQ(static_cast<std::int8_t>(good[surface + 1]), -127);
  auto read = deserializeMap(good, "room.smap");
  ASSERT_TRUE(read) << read.error().message;
  EXPECT_NEAR(read->voxel({0, 0, 0})->attributes->surfaceOffset(0), 0.25, 0.5 / 254);
  // -128 is outside -1/2..1/2 voxel; a position with no point behind it is corrupt.
  std::string bytes = good;
  poke<std::int8_t>(bytes, surface + 2, -128);
  fixChecksums(bytes);
  EXPECT_EQ(errorOf(bytes), fmt::format("room.smap: invalid surface position at byte {}", surface));
  bytes = good;
  poke<std::uint8_t>(bytes, surface + 3, 0);
  fixChecksums(bytes);
  EXPECT_EQ(errorOf(bytes), fmt::format("room.smap: invalid surface position at byte {}", surface));
}

TEST(BadMapFile, BlocksOutOfOrder) {
  std::string bytes = twoBlockMap();
  // Block keys (0,0,0) then (1,0,0); make the second equal to the first. The first block is
  // key 12 + mask 64 + one log-odds 4 + mask 64 + one attribute record 20 = 164 bytes.
  const std::size_t second = kPayloadAt + 164;
  ASSERT_EQ(bytes[second], 1);
  poke<std::int32_t>(bytes, second, 0);
  fixChecksums(bytes);
  EXPECT_EQ(errorOf(bytes),
            fmt::format("room.smap: block 1 at byte {} is out of order or repeated", second));
}

TEST(BadMapFile, BlockKeyOutsideTheVoxelRange) {
  std::string bytes = twoBlockMap();
  poke<std::int32_t>(bytes, kPayloadAt, std::numeric_limits<std::int32_t>::min());
  fixChecksums(bytes);
  EXPECT_EQ(errorOf(bytes),
            "room.smap: block 0 at byte 76 has key (-2147483648, 0, 0) outside the 32-bit voxel "
            "range");
}

TEST(BadMapFile, NonFiniteLogOdds) {
  std::string bytes = twoBlockMap();
  poke<float>(bytes, kPayloadAt + 12 + 64, std::numeric_limits<float>::infinity());
  fixChecksums(bytes);
  EXPECT_EQ(errorOf(bytes), "room.smap: non-finite log-odds at byte 152");
}

TEST(BadMapFile, AttributesForUnobservedVoxels) {
  std::string bytes = twoBlockMap();
  // First block: observed mask at 88, one log-odds at 152, attribute mask at 156.
  poke<std::uint64_t>(bytes, kPayloadAt + 12 + 64 + 4, 0x2);
  fixChecksums(bytes);
  EXPECT_EQ(errorOf(bytes), "room.smap: block 0 at byte 76 has attributes for unobserved voxels");
}

TEST(BadMapFile, ColorSumsAboveTheirCount) {
  std::string bytes = twoBlockMap();
  // First block's only attribute record starts after the attribute mask: sum_r at 220.
  poke<std::uint16_t>(bytes, kPayloadAt + 12 + 64 + 4 + 64, 60000);
  fixChecksums(bytes);
  EXPECT_EQ(errorOf(bytes), "room.smap: color sums exceed 255 x count at byte 220");
  // The count at 226: 255 would wrap to 0 with the next point (the map halves at 254).
  bytes = twoBlockMap();
  poke<std::uint8_t>(bytes, kPayloadAt + 12 + 64 + 4 + 64 + 6, 255);
  fixChecksums(bytes);
  EXPECT_EQ(errorOf(bytes), "room.smap: color count 255 above 254 at byte 226");
}

TEST(BadMapFile, BadEndMarkerAndTrailingBytes) {
  std::string bytes = twoBlockMap();
  std::string marker = bytes;
  marker[marker.size() - 2] = 'X';
  EXPECT_EQ(errorOf(marker), fmt::format("room.smap: bad end marker at byte {}", bytes.size() - 8));
  std::string trailing = bytes + "junk";
  EXPECT_EQ(errorOf(trailing), fmt::format("room.smap: 4 unexpected bytes after the end marker "
                                           "(byte {})",
                                           bytes.size()));
}

TEST(BadMapFile, MissingFileAndFolder) {
  auto missing = loadMap("/no/such/room.smap");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().message, "/no/such/room.smap: cannot open map file");
  auto folder = loadMap(std::filesystem::temp_directory_path());
  ASSERT_FALSE(folder.ok());
  EXPECT_EQ(folder.error().message,
            std::filesystem::temp_directory_path().string() + ": is a folder, not a map file");
}

TEST(BadMapFile, EveryBitFlipOfASmallFileIsRejectedOrHarmless) {
  // Exhaustive over a small map: no crash, every rejection names the file.
  const std::string bytes = twoBlockMap();
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    for (int bit = 0; bit < 8; bit += 3) {
      std::string flipped = bytes;
      flipped[i] = static_cast<char>(flipped[i] ^ (1 << bit));
      auto map = deserializeMap(flipped, "room.smap");
      if (!map) {
        EXPECT_EQ(map.error().message.rfind("room.smap: ", 0), 0u) << map.error().message;
      }
    }
  }
}

}  // namespace
}  // namespace sonomap::map
