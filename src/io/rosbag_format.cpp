#include "rosbag_format.hpp"

#include <bzlib.h>
#include <lz4frame.h>

#include <algorithm>
#include <fstream>
#include <limits>
#include <string_view>
#include <system_error>

#include <fmt/format.h>

#include "sonomap/core/atomic_file.hpp"

namespace sonomap::io::detail {
namespace {

constexpr std::string_view kMagic = "#ROSBAG V2.0\n";
constexpr std::uint8_t kOpMessage = 0x02;
constexpr std::uint8_t kOpBagHeader = 0x03;
constexpr std::uint8_t kOpIndex = 0x04;
constexpr std::uint8_t kOpChunk = 0x05;
constexpr std::uint8_t kOpChunkInfo = 0x06;
constexpr std::uint8_t kOpConnection = 0x07;
constexpr std::size_t kBagHeaderRecordBytes = 4096;  // rosbag pads it so it can be rewritten
// Far above what rosbag writes (headers of a few kB, chunks of 768 kB, images of a few MB), low
// enough that a corrupt length is refused before it is allocated.
constexpr std::uint32_t kMaxHeaderBytes = 16u << 20;
constexpr std::uint32_t kMaxDataBytes = 1u << 30;

std::uint32_t loadU32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
         static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}

void appendU32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}

void appendTime(std::vector<std::uint8_t>& out, std::uint64_t time_ns) {
  appendU32(out, static_cast<std::uint32_t>(time_ns / 1000000000u));
  appendU32(out, static_cast<std::uint32_t>(time_ns % 1000000000u));
}

/// The `name=value` fields of a record header; values are binary.
class Fields {
 public:
  static Expected<Fields> parse(std::span<const std::uint8_t> bytes, const std::string& where) {
    Fields fields;
    std::size_t pos = 0;
    while (pos < bytes.size()) {
      if (bytes.size() - pos < 4) return makeError("{}: header field length is cut off", where);
      const std::uint32_t length = loadU32(bytes.data() + pos);
      pos += 4;
      if (length > bytes.size() - pos) {
        return makeError("{}: header field of {} bytes runs past the header ({} bytes left)", where,
                         length, bytes.size() - pos);
      }
      const std::string_view field(reinterpret_cast<const char*>(bytes.data() + pos), length);
      pos += length;
      const std::size_t eq = field.find('=');
      if (eq == std::string_view::npos) {
        return makeError("{}: header field without '=' (not a bag record)", where);
      }
      fields.values_[std::string(field.substr(0, eq))] = field.substr(eq + 1);
    }
    fields.where_ = where;
    return fields;
  }
  [[nodiscard]] Expected<std::string_view> bytes(const char* name, std::size_t size = 0) const {
    const auto it = values_.find(name);
    if (it == values_.end()) return makeError("{}: record has no '{}' field", where_, name);
    if (size != 0 && it->second.size() != size) {
      return makeError("{}: field '{}' has {} bytes, expected {}", where_, name, it->second.size(),
                       size);
    }
    return it->second;
  }
  [[nodiscard]] Expected<std::uint32_t> u32(const char* name) const {
    auto b = bytes(name, 4);
    if (!b) return b.error();
    return loadU32(reinterpret_cast<const std::uint8_t*>(b->data()));
  }
  [[nodiscard]] Expected<std::uint64_t> timeNs(const char* name) const {
    auto b = bytes(name, 8);
    if (!b) return b.error();
    const auto* p = reinterpret_cast<const std::uint8_t*>(b->data());
    const std::uint32_t nsec = loadU32(p + 4);
    if (nsec >= 1000000000u) return makeError("{}: field '{}' has {} ns", where_, name, nsec);
    return std::uint64_t{loadU32(p)} * 1000000000u + nsec;
  }
  [[nodiscard]] Expected<std::uint8_t> op() const {
    auto b = bytes("op", 1);
    if (!b) return b.error();
    return static_cast<std::uint8_t>((*b)[0]);
  }
  [[nodiscard]] std::string text(const char* name) const {
    const auto it = values_.find(name);
    return it == values_.end() ? std::string() : std::string(it->second);
  }

 private:
  std::map<std::string, std::string_view, std::less<>> values_;
  std::string where_;
};

class FieldWriter {
 public:
  FieldWriter& add(std::string_view name, std::span<const std::uint8_t> value) {
    appendU32(bytes_, static_cast<std::uint32_t>(name.size() + 1 + value.size()));
    bytes_.insert(bytes_.end(), name.begin(), name.end());
    bytes_.push_back('=');
    bytes_.insert(bytes_.end(), value.begin(), value.end());
    return *this;
  }
  FieldWriter& add(std::string_view name, std::string_view value) {
    return add(name, std::span(reinterpret_cast<const std::uint8_t*>(value.data()), value.size()));
  }
  FieldWriter& u8(std::string_view name, std::uint8_t v) { return add(name, std::span(&v, 1)); }
  FieldWriter& u32(std::string_view name, std::uint32_t v) {
    std::vector<std::uint8_t> b;
    appendU32(b, v);
    return add(name, b);
  }
  FieldWriter& u64(std::string_view name, std::uint64_t v) {
    std::vector<std::uint8_t> b;
    appendU32(b, static_cast<std::uint32_t>(v));
    appendU32(b, static_cast<std::uint32_t>(v >> 32));
    return add(name, b);
  }
  FieldWriter& time(std::string_view name, std::uint64_t ns) {
    std::vector<std::uint8_t> b;
    appendTime(b, ns);
    return add(name, b);
  }
  [[nodiscard]] const std::vector<std::uint8_t>& bytes() const { return bytes_; }

 private:
  std::vector<std::uint8_t> bytes_;
};

void appendRecord(std::vector<std::uint8_t>& out, const FieldWriter& header,
                  std::span<const std::uint8_t> data) {
  appendU32(out, static_cast<std::uint32_t>(header.bytes().size()));
  out.insert(out.end(), header.bytes().begin(), header.bytes().end());
  appendU32(out, static_cast<std::uint32_t>(data.size()));
  out.insert(out.end(), data.begin(), data.end());
}

/// The bag header record, padded to kBagHeaderRecordBytes with spaces (its data) so that close()
/// can rewrite it in place once the index position is known.
std::vector<std::uint8_t> bagHeaderRecord(std::uint64_t index_pos, std::uint32_t conn_count,
                                          std::uint32_t chunk_count) {
  FieldWriter header;
  header.u8("op", kOpBagHeader)
      .u64("index_pos", index_pos)
      .u32("conn_count", conn_count)
      .u32("chunk_count", chunk_count);
  const std::vector<std::uint8_t> padding(kBagHeaderRecordBytes - 8 - header.bytes().size(), ' ');
  std::vector<std::uint8_t> record;
  appendRecord(record, header, padding);
  return record;
}

std::string offsetText(const std::filesystem::path& path, std::uint64_t offset) {
  return fmt::format("{}: byte {}", path.string(), offset);
}

/// Grows `out` (when full) towards `size`: a chunk's stated size is only trusted as far as its
/// data decompresses, so a damaged header cannot make the reader allocate a gigabyte up front.
void growOutput(std::vector<std::uint8_t>& out, std::size_t used, std::uint32_t size) {
  if (used < out.size() || out.size() >= size) return;
  out.resize(std::min<std::size_t>(size, std::max<std::size_t>(2 * out.size(), 1u << 20)));
}

Expected<std::vector<std::uint8_t>> decompress(BagCompression compression,
                                               std::span<const std::uint8_t> stored,
                                               std::uint32_t size, const std::string& where) {
  if (compression == BagCompression::kNone) {
    if (stored.size() != size) {
      return makeError("{}: plain chunk holds {} bytes but says {}", where, stored.size(), size);
    }
    return std::vector<std::uint8_t>(stored.begin(), stored.end());
  }
  std::vector<std::uint8_t> out(std::min<std::size_t>(size, 1u << 20));
  std::size_t used = 0;
  const auto sizeError = [&](const char* codec, const char* state) {
    return makeError("{}: {} chunk does not decompress to its {} bytes ({})", where, codec, size,
                     state);
  };
  if (compression == BagCompression::kBz2) {
    bz_stream stream{};
    if (BZ2_bzDecompressInit(&stream, 0, 0) != BZ_OK) {
      return makeError("{}: cannot start bzip2 decompression", where);
    }
    // bzip2's API takes a non-const input; it does not write it.
    stream.next_in = const_cast<char*>(reinterpret_cast<const char*>(stored.data()));
    stream.avail_in = static_cast<unsigned int>(stored.size());
    int rc = BZ_OK;
    while (rc == BZ_OK) {
      growOutput(out, used, size);
      stream.next_out = reinterpret_cast<char*>(out.data() + used);
      stream.avail_out = static_cast<unsigned int>(out.size() - used);
      const unsigned int in_before = stream.avail_in;
      rc = BZ2_bzDecompress(&stream);
      const std::size_t produced = out.size() - stream.avail_out - used;
      used += produced;
      // No progress: the input ended early, or the stream holds more than `size` bytes.
      if (rc == BZ_OK && produced == 0 && stream.avail_in == in_before) rc = BZ_UNEXPECTED_EOF;
    }
    BZ2_bzDecompressEnd(&stream);
    if (rc != BZ_STREAM_END) {
      return makeError("{}: bz2 chunk is corrupt or cut off (bzip2 error {})", where, rc);
    }
    if (used != size) return sizeError("bz2", fmt::format("{} bytes", used).c_str());
    return out;
  }
  LZ4F_dctx* ctx = nullptr;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION))) {
    return makeError("{}: cannot create an lz4 decompression context", where);
  }
  std::size_t in_pos = 0;
  std::size_t hint = 1;
  while (hint != 0 && in_pos < stored.size()) {
    growOutput(out, used, size);
    std::size_t in_size = stored.size() - in_pos;
    std::size_t out_size = out.size() - used;
    hint = LZ4F_decompress(ctx, out.data() + used, &out_size, stored.data() + in_pos, &in_size,
                           nullptr);
    if (LZ4F_isError(hint)) {
      const std::string reason = LZ4F_getErrorName(hint);
      LZ4F_freeDecompressionContext(ctx);
      return makeError("{}: lz4 chunk is corrupt ({})", where, reason);
    }
    in_pos += in_size;
    used += out_size;
    if (in_size == 0 && out_size == 0) break;  // no progress: it holds more than `size` bytes
  }
  LZ4F_freeDecompressionContext(ctx);
  if (hint != 0) return sizeError("lz4", "cut off");
  if (used != size) return sizeError("lz4", fmt::format("{} bytes", used).c_str());
  return out;
}

Expected<std::vector<std::uint8_t>> compress(BagCompression compression,
                                             std::span<const std::uint8_t> data) {
  if (compression == BagCompression::kNone)
    return std::vector<std::uint8_t>(data.begin(), data.end());
  if (compression == BagCompression::kBz2) {
    // bzip2's bound: 1 % plus 600 bytes.
    std::vector<std::uint8_t> out(data.size() + data.size() / 100 + 601);
    unsigned int out_size = static_cast<unsigned int>(out.size());
    const int rc =
        BZ2_bzBuffToBuffCompress(reinterpret_cast<char*>(out.data()), &out_size,
                                 const_cast<char*>(reinterpret_cast<const char*>(data.data())),
                                 static_cast<unsigned int>(data.size()), 9, 0, 30);
    if (rc != BZ_OK) return makeError("bzip2 compression failed (error {})", rc);
    out.resize(out_size);
    return out;
  }
  // The frame roslz4 writes: 4 MB independent blocks and a content checksum.
  LZ4F_preferences_t prefs{};
  prefs.frameInfo.blockSizeID = LZ4F_max4MB;
  prefs.frameInfo.blockMode = LZ4F_blockIndependent;
  prefs.frameInfo.contentChecksumFlag = LZ4F_contentChecksumEnabled;
  std::vector<std::uint8_t> out(LZ4F_compressFrameBound(data.size(), &prefs));
  const std::size_t n =
      LZ4F_compressFrame(out.data(), out.size(), data.data(), data.size(), &prefs);
  if (LZ4F_isError(n)) return makeError("lz4 compression failed ({})", LZ4F_getErrorName(n));
  out.resize(n);
  return out;
}

Expected<BagConnection> parseConnection(const Fields& header, std::span<const std::uint8_t> data,
                                        const std::string& where) {
  auto id = header.u32("conn");
  if (!id) return id.error();
  auto info = Fields::parse(data, where + " (connection header)");
  if (!info) return info.error();
  BagConnection c;
  c.id = *id;
  c.topic = header.text("topic");
  c.type = info->text("type");
  c.md5sum = info->text("md5sum");
  c.message_definition = info->text("message_definition");
  if (c.topic.empty()) c.topic = info->text("topic");
  if (c.topic.empty() || c.type.empty() || c.md5sum.empty()) {
    return makeError("{}: connection {} lacks its topic, type or md5sum", where, c.id);
  }
  return c;
}

/// Passes a message record (its header and bytes, found at `location`) to `visit`.
Status visitMessage(const Fields& header, const std::map<std::uint32_t, BagConnection>& connections,
                    const BagMessageLocation& location, std::span<const std::uint8_t> data,
                    const std::string& at, const BagMessageVisitor& visit) {
  auto id = header.u32("conn");
  if (!id) return id.error();
  auto time = header.timeNs("time");
  if (!time) return time.error();
  const auto c = connections.find(*id);
  if (c == connections.end()) {
    return makeError("{}: message on connection {} before its connection record", at, *id);
  }
  return visit(c->second, *time, location, data);
}

/// The records of a decompressed chunk: connections and messages.
Status scanChunk(std::span<const std::uint8_t> chunk, const BagMessageLocation& base,
                 const std::string& where, std::map<std::uint32_t, BagConnection>& connections,
                 const BagMessageVisitor& visit) {
  std::size_t pos = 0;
  while (pos < chunk.size()) {
    const std::string at = fmt::format("{} (chunk byte {})", where, pos);
    if (chunk.size() - pos < 8) return makeError("{}: record cut off", at);
    const std::uint32_t header_len = loadU32(chunk.data() + pos);
    if (header_len > chunk.size() - pos - 8) {
      return makeError("{}: record header of {} bytes runs past the chunk", at, header_len);
    }
    auto header = Fields::parse(chunk.subspan(pos + 4, header_len), at);
    if (!header) return header.error();
    const std::size_t data_pos = pos + 8 + header_len;
    const std::uint32_t data_len = loadU32(chunk.data() + pos + 4 + header_len);
    if (data_len > chunk.size() - data_pos) {
      return makeError("{}: record data of {} bytes runs past the chunk", at, data_len);
    }
    const auto data = chunk.subspan(data_pos, data_len);
    auto op = header->op();
    if (!op) return op.error();
    if (*op == kOpConnection) {
      auto c = parseConnection(*header, data, at);
      if (!c) return c.error();
      connections[c->id] = std::move(*c);
    } else if (*op == kOpMessage) {
      BagMessageLocation location = base;
      location.offset = static_cast<std::uint32_t>(data_pos);
      location.size = data_len;
      if (Status st = visitMessage(*header, connections, location, data, at, visit); !st) {
        return st;
      }
    } else {
      return makeError("{}: record op {:#04x} inside a chunk (only connections and messages)", at,
                       *op);
    }
    pos = data_pos + data_len;
  }
  return {};
}

Expected<std::vector<std::uint8_t>> readAt(std::ifstream& in, std::uint64_t pos, std::size_t size,
                                           const std::filesystem::path& path) {
  std::vector<std::uint8_t> bytes(size);
  in.seekg(static_cast<std::streamoff>(pos));
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size));
  if (!in) return makeError("{}: read error", offsetText(path, pos));
  return bytes;
}

}  // namespace

std::string_view toString(BagCompression compression) {
  switch (compression) {
    case BagCompression::kNone:
      return "none";
    case BagCompression::kBz2:
      return "bz2";
    case BagCompression::kLz4:
      return "lz4";
  }
  return "none";
}

Expected<BagCompression> parseBagCompression(std::string_view name) {
  if (name == "none") return BagCompression::kNone;
  if (name == "bz2") return BagCompression::kBz2;
  if (name == "lz4") return BagCompression::kLz4;
  return makeError("unknown bag compression '{}' (none, bz2 or lz4)", std::string(name));
}

Status scanBag(const std::filesystem::path& path, const BagMessageVisitor& visit,
               std::map<std::uint32_t, BagConnection>* connections_out) {
  if (Status s = checkRegularFileForReading(path); !s) return s;
  std::error_code ec;
  const std::uint64_t file_size = std::filesystem::file_size(path, ec);
  if (ec) return makeError("{}: file not found", path.string());
  std::ifstream in(path, std::ios::binary);
  if (!in) return makeError("{}: cannot open for reading", path.string());
  std::string magic(kMagic.size(), '\0');
  in.read(magic.data(), static_cast<std::streamsize>(magic.size()));
  if (!in || magic != kMagic) {
    if (in && magic.starts_with("#ROSBAG V")) {
      return makeError(
          "{}: ROS bag format {}; only 2.0 is read (rewrite it as 2.0 with `rosbag filter {} "
          "new.bag True`)",
          path.string(), magic.substr(9, magic.find('\n') - 9), path.string());
    }
    return makeError("{}: not a ROS bag (it does not start with '#ROSBAG V2.0')", path.string());
  }
  std::map<std::uint32_t, BagConnection> connections;
  std::uint64_t pos = kMagic.size();
  std::uint8_t length_bytes[4];
  while (pos < file_size) {
    const std::string at = offsetText(path, pos);
    if (file_size - pos < 8) return makeError("{}: record cut off (file truncated?)", at);
    in.seekg(static_cast<std::streamoff>(pos));
    in.read(reinterpret_cast<char*>(length_bytes), 4);
    if (!in) return makeError("{}: read error", at);
    const std::uint32_t header_len = loadU32(length_bytes);
    if (header_len > kMaxHeaderBytes || header_len > file_size - pos - 8) {
      return makeError("{}: record header of {} bytes runs past the end of the file ({} left)", at,
                       header_len, file_size - pos - 8);
    }
    auto header_bytes = readAt(in, pos + 4, header_len + 4, path);
    if (!header_bytes) return header_bytes.error();
    const std::uint32_t data_len = loadU32(header_bytes->data() + header_len);
    const std::uint64_t data_pos = pos + 8 + header_len;
    if (data_len > kMaxDataBytes || data_len > file_size - data_pos) {
      return makeError("{}: record data of {} bytes runs past the end of the file ({} left)", at,
                       data_len, file_size - data_pos);
    }
    auto header = Fields::parse(std::span(*header_bytes).first(header_len), at);
    if (!header) return header.error();
    auto op = header->op();
    if (!op) return op.error();
    if (*op == kOpChunk) {
      auto size = header->u32("size");
      if (!size) return size.error();
      if (*size > kMaxDataBytes) return makeError("{}: chunk of {} bytes is too large", at, *size);
      auto compression = parseBagCompression(header->text("compression"));
      if (!compression) return makeError("{}: {}", at, compression.error().message);
      auto stored = readAt(in, data_pos, data_len, path);
      if (!stored) return stored.error();
      auto chunk = decompress(*compression, *stored, *size, at);
      if (!chunk) return chunk.error();
      BagMessageLocation base;
      base.chunk_data_pos = data_pos;
      base.chunk_stored_size = data_len;
      base.chunk_size = *size;
      base.compression = *compression;
      if (Status s = scanChunk(*chunk, base, at, connections, visit); !s) return s;
    } else if (*op == kOpConnection) {
      auto data = readAt(in, data_pos, data_len, path);
      if (!data) return data.error();
      auto c = parseConnection(*header, *data, at);
      if (!c) return c.error();
      connections.try_emplace(c->id, std::move(*c));
    } else if (*op == kOpMessage) {
      // Outside a chunk (not written by rosbag 2.0, but legal): the message is its own "chunk".
      auto data = readAt(in, data_pos, data_len, path);
      if (!data) return data.error();
      const BagMessageLocation location{data_pos, data_len, data_len, BagCompression::kNone,
                                        0,        data_len};
      if (Status st = visitMessage(*header, connections, location, *data, at, visit); !st) {
        return st;
      }
    } else if (*op != kOpBagHeader && *op != kOpIndex && *op != kOpChunkInfo) {
      return makeError("{}: unknown record op {:#04x}", at, *op);
    }
    pos = data_pos + data_len;
  }
  if (connections_out != nullptr) *connections_out = std::move(connections);
  return {};
}

Expected<std::vector<std::uint8_t>> readBagMessage(const std::filesystem::path& path,
                                                   const BagMessageLocation& location) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return makeError("{}: cannot open for reading", path.string());
  if (std::uint64_t{location.offset} + location.size > location.chunk_size) {
    return makeError("{}: message runs past its chunk", offsetText(path, location.chunk_data_pos));
  }
  if (location.compression == BagCompression::kNone) {
    return readAt(in, location.chunk_data_pos + location.offset, location.size, path);
  }
  auto stored = readAt(in, location.chunk_data_pos, location.chunk_stored_size, path);
  if (!stored) return stored.error();
  auto chunk = decompress(location.compression, *stored, location.chunk_size,
                          offsetText(path, location.chunk_data_pos));
  if (!chunk) return chunk.error();
  return std::vector<std::uint8_t>(chunk->begin() + location.offset,
                                   chunk->begin() + location.offset + location.size);
}

BagWriter::BagWriter(std::ostream& out, BagCompression compression, std::size_t chunk_bytes)
    : out_(out), compression_(compression), chunk_bytes_(chunk_bytes) {
  out_.write(kMagic.data(), static_cast<std::streamsize>(kMagic.size()));
  const auto record = bagHeaderRecord(0, 0, 0);
  out_.write(reinterpret_cast<const char*>(record.data()),
             static_cast<std::streamsize>(record.size()));
}

std::uint32_t BagWriter::addConnection(const std::string& topic, const std::string& type,
                                       const std::string& md5sum,
                                       const std::string& message_definition) {
  const auto id = static_cast<std::uint32_t>(connections_.size());
  connections_.push_back({id, topic, type, md5sum, message_definition});
  connection_written_.push_back(false);
  return id;
}

namespace {
std::vector<std::uint8_t> connectionRecord(const BagConnection& c) {
  FieldWriter header;
  header.u8("op", kOpConnection).u32("conn", c.id).add("topic", c.topic);
  FieldWriter info;
  info.add("topic", c.topic)
      .add("type", c.type)
      .add("md5sum", c.md5sum)
      .add("message_definition", c.message_definition);
  std::vector<std::uint8_t> record;
  appendRecord(record, header, info.bytes());
  return record;
}
}  // namespace

Status BagWriter::write(std::uint32_t connection, std::uint64_t time_ns,
                        std::span<const std::uint8_t> message) {
  if (closed_ || connection >= connections_.size()) {
    return makeError("bag writer: write on {} connection {}", closed_ ? "a closed bag," : "unknown",
                     connection);
  }
  if (message.size() > kMaxDataBytes) {
    return makeError("bag writer: message of {} bytes is too large", message.size());
  }
  if (!connection_written_[connection]) {
    const auto record = connectionRecord(connections_[connection]);
    chunk_.insert(chunk_.end(), record.begin(), record.end());
    connection_written_[connection] = true;
  }
  if (chunk_index_.empty()) chunk_start_ns_ = chunk_end_ns_ = time_ns;
  chunk_start_ns_ = std::min(chunk_start_ns_, time_ns);
  chunk_end_ns_ = std::max(chunk_end_ns_, time_ns);
  chunk_index_[connection].push_back({time_ns, static_cast<std::uint32_t>(chunk_.size())});
  FieldWriter header;
  header.u8("op", kOpMessage).u32("conn", connection).time("time", time_ns);
  appendRecord(chunk_, header, message);
  if (chunk_.size() >= chunk_bytes_) return flushChunk();
  return {};
}

Status BagWriter::flushChunk() {
  if (chunk_.empty()) return {};
  if (chunk_.size() > kMaxDataBytes) return makeError("bag writer: chunk too large");
  ChunkInfo info;
  info.chunk_pos = static_cast<std::uint64_t>(out_.tellp());
  info.start_ns = chunk_start_ns_;
  info.end_ns = chunk_end_ns_;
  auto stored = compress(compression_, chunk_);
  if (!stored) return stored.error();
  std::vector<std::uint8_t> records;
  FieldWriter header;
  header.u8("op", kOpChunk)
      .add("compression", toString(compression_))
      .u32("size", static_cast<std::uint32_t>(chunk_.size()));
  appendRecord(records, header, *stored);
  for (const auto& [connection, entries] : chunk_index_) {
    FieldWriter index;
    index.u8("op", kOpIndex)
        .u32("ver", 1)
        .u32("conn", connection)
        .u32("count", static_cast<std::uint32_t>(entries.size()));
    std::vector<std::uint8_t> data;
    for (const IndexEntry& e : entries) {
      appendTime(data, e.time_ns);
      appendU32(data, e.offset);
    }
    appendRecord(records, index, data);
    info.counts[connection] = static_cast<std::uint32_t>(entries.size());
  }
  out_.write(reinterpret_cast<const char*>(records.data()),
             static_cast<std::streamsize>(records.size()));
  chunk_infos_.push_back(std::move(info));
  chunk_.clear();
  chunk_index_.clear();
  if (!out_) return makeError("write error");
  return {};
}

Status BagWriter::close() {
  if (closed_) return {};
  if (Status s = flushChunk(); !s) return s;
  closed_ = true;
  const auto index_pos = static_cast<std::uint64_t>(out_.tellp());
  std::vector<std::uint8_t> records;
  for (const BagConnection& c : connections_) {
    const auto record = connectionRecord(c);
    records.insert(records.end(), record.begin(), record.end());
  }
  for (const ChunkInfo& info : chunk_infos_) {
    FieldWriter header;
    header.u8("op", kOpChunkInfo)
        .u32("ver", 1)
        .u64("chunk_pos", info.chunk_pos)
        .time("start_time", info.start_ns)
        .time("end_time", info.end_ns)
        .u32("count", static_cast<std::uint32_t>(info.counts.size()));
    std::vector<std::uint8_t> data;
    for (const auto& [connection, count] : info.counts) {
      appendU32(data, connection);
      appendU32(data, count);
    }
    appendRecord(records, header, data);
  }
  out_.write(reinterpret_cast<const char*>(records.data()),
             static_cast<std::streamsize>(records.size()));
  // The header now points at the index.
  const auto bag_header =
      bagHeaderRecord(index_pos, static_cast<std::uint32_t>(connections_.size()),
                      static_cast<std::uint32_t>(chunk_infos_.size()));
  out_.seekp(static_cast<std::streamoff>(kMagic.size()));
  out_.write(reinterpret_cast<const char*>(bag_header.data()),
             static_cast<std::streamsize>(bag_header.size()));
  out_.seekp(0, std::ios::end);
  if (!out_) return makeError("write error");
  return {};
}

}  // namespace sonomap::io::detail
