#include "sonomap/map/map_file.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <new>
#include <system_error>

#include "crc32.hpp"
#include "sonomap/core/atomic_file.hpp"

namespace sonomap::map {
namespace {

static_assert(std::endian::native == std::endian::little,
              "the .smap writer assumes a little-endian host");

constexpr char kMagic[8] = {'S', 'O', 'N', 'O', 'M', 'A', 'P', '\0'};
constexpr char kEndMagic[8] = {'S', 'M', 'A', 'P', 'E', 'N', 'D', '\0'};
constexpr std::size_t kHeaderBytes = 8 + 4 + 4 + 6 * 8 + 8 + 4;
// One voxel's attribute record: u16 sums, u8 count, u8 histogram, i8 surface offsets, u8 surface
// count (version 3); the same without the surface (version 2); u32 sums, u16 count, u16 histogram
// (version 1).
constexpr std::size_t kAttributeBytesV2 = 3 * 2 + 1 + MaterialHistogram::kBins;
constexpr std::size_t kAttributeBytes = kAttributeBytesV2 + 3 + 1;
constexpr std::size_t kAttributeBytesV1 = 3 * 4 + 2 + MaterialHistogram::kBins * 2;
constexpr std::uint32_t kOldestMapFileVersion = 1;

class Writer {
 public:
  template <typename T>
  void put(T value) {
    char raw[sizeof(T)];
    std::memcpy(raw, &value, sizeof(T));
    out_.append(raw, sizeof(T));
  }
  void putBytes(const char* data, std::size_t n) { out_.append(data, n); }
  std::string& str() { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  Reader(std::string_view bytes, const std::string& what) : bytes_(bytes), what_(what) {}
  template <typename T>
  bool get(T& value, const char* field) {
    if (bytes_.size() - offset_ < sizeof(T)) {
      error_ = makeError("{}: truncated at byte {} (reading {}; file has {} bytes)", what_, offset_,
                         field, bytes_.size());
      return false;
    }
    std::memcpy(&value, bytes_.data() + offset_, sizeof(T));
    offset_ += sizeof(T);
    return true;
  }
  bool skip(std::size_t n, const char* field) {
    if (bytes_.size() - offset_ < n) {
      error_ = makeError("{}: truncated at byte {} (reading {}; file has {} bytes)", what_, offset_,
                         field, bytes_.size());
      return false;
    }
    offset_ += n;
    return true;
  }
  [[nodiscard]] std::size_t offset() const { return offset_; }
  [[nodiscard]] const Error& error() const { return error_; }
  void fail(Error e) { error_ = std::move(e); }

 private:
  std::string_view bytes_;
  const std::string& what_;
  std::size_t offset_ = 0;
  Error error_;
};

void putMask(Writer& w, const BlockMask& m) {
  for (auto word : m.words) w.put(word);
}
bool getMask(Reader& r, BlockMask& m, const char* field) {
  for (auto& word : m.words)
    if (!r.get(word, field)) return false;
  return true;
}

/// The file's first bytes (the whole file, or at least its first 8).
Status checkMagic(std::string_view first_bytes, const std::string& what) {
  if (first_bytes.empty()) return makeError("{}: file is empty (0 bytes; not a map file)", what);
  if (first_bytes.size() < sizeof(kMagic) ||
      std::memcmp(first_bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    return makeError("{}: not a sonomap map file (bad magic at byte 0)", what);
  }
  return {};
}

}  // namespace

std::string serializeMap(const VoxelMap& map) {
  Writer w;
  std::vector<std::pair<VoxelKey, const VoxelBlock*>> blocks;
  map.forEachBlock([&](const VoxelKey& key, const VoxelBlock& block) {
    if (block.observed.any()) blocks.emplace_back(key, &block);
  });
  // Sorted so that equal maps give identical files, whatever the hash table's order.
  std::sort(blocks.begin(), blocks.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });

  const MapOptions& o = map.options();
  w.putBytes(kMagic, sizeof(kMagic));
  w.put(kMapFileVersion);
  w.put(static_cast<std::uint32_t>(kHeaderBytes));
  for (double v : {o.resolution_m, o.occupancy.prob_hit, o.occupancy.prob_miss,
                   o.occupancy.clamp_min, o.occupancy.clamp_max, o.occupancy.occupancy_threshold}) {
    w.put(v);
  }
  w.put(static_cast<std::uint64_t>(blocks.size()));
  w.put(crc32(w.str()));

  const std::size_t payload_start = w.str().size();
  for (const auto& [key, block] : blocks) {
    w.put(key.x);
    w.put(key.y);
    w.put(key.z);
    putMask(w, block->observed);
    for (float v : block->log_odds) w.put(v);
    putMask(w, block->has_attributes);
    for (const VoxelAttributes& a : block->attributes) {
      w.put(a.sum_r);
      w.put(a.sum_g);
      w.put(a.sum_b);
      w.put(a.color_count);
      for (auto c : a.histogram.counts()) w.put(c);
      for (auto d : a.surface_offset) w.put(d);
      w.put(a.surface_count);
    }
  }
  const std::uint32_t payload_crc =
      crc32(std::string_view(w.str()).substr(payload_start, w.str().size() - payload_start));
  w.put(payload_crc);
  w.putBytes(kEndMagic, sizeof(kEndMagic));
  return std::move(w.str());
}

// A mean color above 255 is impossible: such sums come from a corrupt file.
Status checkColorSums(const std::uint32_t (&sum)[3], std::uint32_t count, const std::string& what,
                      std::size_t record_at) {
  const std::uint64_t max_sum = std::uint64_t{255} * count;
  if (sum[0] > max_sum || sum[1] > max_sum || sum[2] > max_sum) {
    return makeError("{}: color sums exceed 255 x count at byte {}", what, record_at);
  }
  return {};
}

// A version-3 record, as the map holds it, or a version-2 one (no surface position: unknown).
Status readAttributes(Reader& r, VoxelAttributes& a, std::uint32_t version,
                      const std::string& what) {
  const std::size_t record_at = r.offset();
  std::array<MaterialHistogram::Count, MaterialHistogram::kBins> counts{};
  r.get(a.sum_r, "color");
  r.get(a.sum_g, "color");
  r.get(a.sum_b, "color");
  r.get(a.color_count, "color count");
  for (auto& c : counts) r.get(c, "histogram");
  a.histogram.setCounts(counts);
  if (version >= 3) {
    for (auto& d : a.surface_offset) r.get(d, "surface offset");
    r.get(a.surface_count, "surface count");
    const bool in_range = std::all_of(a.surface_offset.begin(), a.surface_offset.end(),
                                      [](std::int8_t d) { return d >= -127; });
    const bool zero = std::all_of(a.surface_offset.begin(), a.surface_offset.end(),
                                  [](std::int8_t d) { return d == 0; });
    if (!in_range || a.surface_count > VoxelAttributes::kMaxColorCount ||
        (a.surface_count == 0 && !zero)) {
      return makeError("{}: invalid surface position at byte {}", what,
                       record_at + kAttributeBytesV2);
    }
  }
  if (a.color_count > VoxelAttributes::kMaxColorCount) {
    return makeError("{}: color count {} above {} at byte {}", what, a.color_count,
                     VoxelAttributes::kMaxColorCount, record_at + 6);
  }
  return checkColorSums({a.sum_r, a.sum_g, a.sum_b}, a.color_count, what, record_at);
}

// A version-1 record (32-bit sums, 16-bit counts) brought to today's widths: color sums scaled to
// a count of at most 254 (the same mean), and all histogram bins halved together until the
// largest fits in 8 bits, as the map halves them. Colors and materials are kept (to rounding).
Status readAttributesV1(Reader& r, VoxelAttributes& a, const std::string& what) {
  std::uint32_t sum[3] = {};
  std::uint16_t count = 0;
  std::array<std::uint16_t, MaterialHistogram::kBins> wide{};
  for (std::uint32_t& v : sum) r.get(v, "color");
  r.get(count, "color count");
  for (auto& c : wide) r.get(c, "histogram");
  if (Status st = checkColorSums(sum, count, what, r.offset() - kAttributeBytesV1); !st) return st;
  if (count > VoxelAttributes::kMaxColorCount) {  // the same mean over fewer points
    const std::uint64_t to = VoxelAttributes::kMaxColorCount;
    for (std::uint32_t& v : sum) v = static_cast<std::uint32_t>((v * to + count / 2) / count);
    count = static_cast<std::uint16_t>(to);
  }
  a.sum_r = static_cast<std::uint16_t>(sum[0]);
  a.sum_g = static_cast<std::uint16_t>(sum[1]);
  a.sum_b = static_cast<std::uint16_t>(sum[2]);
  a.color_count = static_cast<std::uint8_t>(count);
  while (*std::max_element(wide.begin(), wide.end()) >
         std::numeric_limits<MaterialHistogram::Count>::max()) {
    for (auto& c : wide) c = static_cast<std::uint16_t>(c >> 1);
  }
  std::array<MaterialHistogram::Count, MaterialHistogram::kBins> counts{};
  for (std::size_t i = 0; i < counts.size(); ++i) {
    counts[i] = static_cast<MaterialHistogram::Count>(wide[i]);
  }
  a.histogram.setCounts(counts);
  return {};
}

Expected<VoxelMap> deserializeMap(std::string_view bytes, const std::string& what) {
  Reader r(bytes, what);
  if (Status s = checkMagic(bytes, what); !s) return s.error();
  r.skip(sizeof(kMagic), "magic");
  std::uint32_t version = 0, header_bytes = 0;
  if (!r.get(version, "version")) return r.error();
  if (version < kOldestMapFileVersion || version > kMapFileVersion) {
    return makeError("{}: unsupported map file version {} (this build reads versions {} to {})",
                     what, version, kOldestMapFileVersion, kMapFileVersion);
  }
  if (!r.get(header_bytes, "header size")) return r.error();
  if (header_bytes != kHeaderBytes) {
    return makeError("{}: header size {} at byte 12 does not match version {} ({})", what,
                     header_bytes, version, kHeaderBytes);
  }
  MapOptions o;
  for (double* v :
       {&o.resolution_m, &o.occupancy.prob_hit, &o.occupancy.prob_miss, &o.occupancy.clamp_min,
        &o.occupancy.clamp_max, &o.occupancy.occupancy_threshold}) {
    if (!r.get(*v, "map options")) return r.error();
  }
  std::uint64_t block_count = 0;
  if (!r.get(block_count, "block count")) return r.error();
  const std::uint32_t header_crc_expected = crc32(bytes.substr(0, r.offset()));
  std::uint32_t header_crc = 0;
  if (!r.get(header_crc, "header checksum")) return r.error();
  if (header_crc != header_crc_expected) {
    return makeError("{}: header checksum mismatch (byte {}): the file is corrupt", what,
                     r.offset() - 4);
  }
  if (const Status s = o.validate(); !s) return makeError("{}: {}", what, s.error().message);
  // Each block needs at least its key and two masks.
  constexpr std::size_t kMinBlockBytes = 12 + 2 * kBlockWords * 8;
  if (block_count > (bytes.size() - r.offset()) / kMinBlockBytes) {
    return makeError(
        "{}: truncated or corrupt: the header announces {} blocks, more than the file's {} bytes "
        "can hold",
        what, block_count, bytes.size());
  }

  VoxelMap map(o);
  const std::size_t payload_start = r.offset();
  VoxelKey previous{};
  for (std::uint64_t b = 0; b < block_count; ++b) {
    const std::size_t block_offset = r.offset();
    VoxelKey key;
    if (!r.get(key.x, "block key") || !r.get(key.y, "block key") || !r.get(key.z, "block key"))
      return r.error();
    if (b > 0 && !(previous < key)) {
      return makeError("{}: block {} at byte {} is out of order or repeated", what, b,
                       block_offset);
    }
    previous = key;
    // Voxel keys are block key * 8 + 0..7 in 32 bits: a larger block key cannot come from a map.
    constexpr std::int32_t kMaxBlockKey = std::numeric_limits<std::int32_t>::max() >> kBlockBits;
    constexpr std::int32_t kMinBlockKey = std::numeric_limits<std::int32_t>::min() >> kBlockBits;
    for (const std::int32_t k : {key.x, key.y, key.z}) {
      if (k < kMinBlockKey || k > kMaxBlockKey) {
        return makeError(
            "{}: block {} at byte {} has key ({}, {}, {}) outside the 32-bit voxel range", what, b,
            block_offset, key.x, key.y, key.z);
      }
    }
    VoxelBlock block;
    if (!getMask(r, block.observed, "observed mask")) return r.error();
    block.log_odds.resize(static_cast<std::size_t>(block.observed.count()));
    for (float& v : block.log_odds) {
      if (!r.get(v, "log-odds")) return r.error();
      if (!std::isfinite(v))
        return makeError("{}: non-finite log-odds at byte {}", what, r.offset() - 4);
    }
    if (!getMask(r, block.has_attributes, "attribute mask")) return r.error();
    for (int w = 0; w < kBlockWords; ++w) {
      if (block.has_attributes.words[w] & ~block.observed.words[w]) {
        return makeError("{}: block {} at byte {} has attributes for unobserved voxels", what, b,
                         block_offset);
      }
    }
    const int n = block.has_attributes.count();
    const std::size_t record_bytes = version == 1   ? kAttributeBytesV1
                                     : version == 2 ? kAttributeBytesV2
                                                    : kAttributeBytes;
    if (bytes.size() - r.offset() < static_cast<std::size_t>(n) * record_bytes) {
      return makeError("{}: truncated at byte {} (reading {} voxel attributes; file has {} bytes)",
                       what, r.offset(), n, bytes.size());
    }
    block.attributes.resize(static_cast<std::size_t>(n));
    for (VoxelAttributes& a : block.attributes) {
      const Status read =
          version == 1 ? readAttributesV1(r, a, what) : readAttributes(r, a, version, what);
      if (!read) return read.error();
    }
    map.blockAt(key) = std::move(block);
  }
  const std::uint32_t payload_crc_expected =
      crc32(bytes.substr(payload_start, r.offset() - payload_start));
  std::uint32_t payload_crc = 0;
  if (!r.get(payload_crc, "payload checksum")) return r.error();
  if (payload_crc != payload_crc_expected) {
    return makeError("{}: payload checksum mismatch (byte {}): the file is corrupt", what,
                     r.offset() - 4);
  }
  char end_magic[8];
  for (char& c : end_magic)
    if (!r.get(c, "end marker")) return r.error();
  if (std::memcmp(end_magic, kEndMagic, sizeof(kEndMagic)) != 0) {
    return makeError("{}: bad end marker at byte {}", what, r.offset() - 8);
  }
  if (r.offset() != bytes.size()) {
    return makeError("{}: {} unexpected bytes after the end marker (byte {})", what,
                     bytes.size() - r.offset(), r.offset());
  }
  return map;
}

Status saveMap(const VoxelMap& map, const std::filesystem::path& path) {
  const std::string bytes = serializeMap(map);
  return writeFileAtomically(path, [&](std::ostream& out) -> Status {
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return {};
  });
}

Expected<VoxelMap> loadMap(const std::filesystem::path& path) {
  const std::string what = path.string();
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(path, ec);
  if (std::filesystem::is_directory(status)) {
    return makeError("{}: is a folder, not a map file", what);
  }
  if (std::filesystem::exists(status) && !std::filesystem::is_regular_file(status)) {
    // A device or FIFO: /dev/zero would be read forever, a FIFO blocks the open.
    return makeError("{}: not a regular file ({}), not a map file", what,
                     fileTypeName(status.type()));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return makeError("{}: cannot open map file", what);
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) return makeError("{}: cannot get the file size: {}", what, ec.message());
  // The magic first: a large file of another kind is rejected without reading it.
  std::string bytes(static_cast<std::size_t>(std::min<std::uintmax_t>(size, sizeof(kMagic))), '\0');
  if (!in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()))) {
    return makeError("{}: read error at byte 0", what);
  }
  if (Status s = checkMagic(bytes, what); !s) return s.error();
  if (size > std::numeric_limits<std::size_t>::max() || size > bytes.max_size()) {
    return makeError("{}: {} bytes are more than this machine can hold", what, size);
  }
  try {
    bytes.resize(static_cast<std::size_t>(size));
  } catch (const std::bad_alloc&) {
    return makeError("{}: {} bytes are more than this machine can hold", what, size);
  }
  const std::streamsize rest = static_cast<std::streamsize>(size - sizeof(kMagic));
  if (!in.read(bytes.data() + sizeof(kMagic), rest)) {
    return makeError("{}: read error at byte {} (the file has {} bytes)", what,
                     static_cast<std::uintmax_t>(sizeof(kMagic)) +
                         static_cast<std::uintmax_t>(std::max<std::streamsize>(in.gcount(), 0)),
                     size);
  }
  return deserializeMap(bytes, what);
}

}  // namespace sonomap::map
