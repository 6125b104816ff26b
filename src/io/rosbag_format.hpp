#pragma once
// The ROS bag 2.0 container (wiki.ros.org/Bags/Format/2.0), read and written without ROS:
// records of a header (length-prefixed `name=value` fields) and data; messages and connection
// records sit in chunks, stored plain, bz2 or lz4 (the LZ4 frame format roslz4 writes).

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <ostream>
#include <span>
#include <string>
#include <vector>

#include "sonomap/core/error.hpp"
#include "sonomap/io/rosbag.hpp"

namespace sonomap::io::detail {

using io::BagCompression;

/// One topic of a bag as its connection record describes it.
struct BagConnection {
  std::uint32_t id = 0;
  std::string topic;
  std::string type;    ///< e.g. "sensor_msgs/Image"
  std::string md5sum;  ///< of the message definition, identifies the layout
  std::string message_definition;
};

/// Where a message's serialized bytes are: `offset` bytes into the uncompressed data of the chunk
/// whose data starts at file offset `chunk_data_pos` (a message outside any chunk: kNone with its
/// own data as the "chunk").
struct BagMessageLocation {
  std::uint64_t chunk_data_pos = 0;
  std::uint32_t chunk_stored_size = 0;  ///< bytes of chunk data in the file
  std::uint32_t chunk_size = 0;         ///< uncompressed
  BagCompression compression = BagCompression::kNone;
  std::uint32_t offset = 0;
  std::uint32_t size = 0;
};

/// Called for every message in file order, with its bytes (valid during the call only).
using BagMessageVisitor =
    std::function<Status(const BagConnection& connection, std::uint64_t record_time_ns,
                         const BagMessageLocation& location, std::span<const std::uint8_t> data)>;

/// Reads the whole bag once, in file order (so a bag whose recording was cut before its index
/// was written still reads): connection records are collected, each message is passed to
/// `visit`. Errors name the file and the byte offset: not a bag, another format version, a
/// truncated or oversized record, a missing header field, an unknown compression, a chunk that
/// does not decompress to its stated size, a message on an unknown connection.
[[nodiscard]] Status scanBag(const std::filesystem::path& path, const BagMessageVisitor& visit,
                             std::map<std::uint32_t, BagConnection>* connections = nullptr);

/// The bytes of one message found by scanBag (decompressing its chunk if needed).
[[nodiscard]] Expected<std::vector<std::uint8_t>> readBagMessage(
    const std::filesystem::path& path, const BagMessageLocation& location);

/// Writes a bag 2.0 as rosbag does: the 4096-byte bag header, chunks of about `chunk_bytes`
/// (each followed by its per-connection index records), then the connection and chunk-info
/// records the header points at, so rosbag (and rqt_bag) open it without reindexing.
class BagWriter {
 public:
  BagWriter(std::ostream& out, BagCompression compression, std::size_t chunk_bytes = 768 * 1024);
  /// Registers a topic; returns its connection id.
  std::uint32_t addConnection(const std::string& topic, const std::string& type,
                              const std::string& md5sum, const std::string& message_definition);
  [[nodiscard]] Status write(std::uint32_t connection, std::uint64_t time_ns,
                             std::span<const std::uint8_t> message);
  /// Flushes the last chunk, writes the index and rewrites the bag header.
  [[nodiscard]] Status close();

 private:
  [[nodiscard]] Status flushChunk();

  struct IndexEntry {
    std::uint64_t time_ns;
    std::uint32_t offset;
  };
  struct ChunkInfo {
    std::uint64_t chunk_pos;
    std::uint64_t start_ns, end_ns;
    std::map<std::uint32_t, std::uint32_t> counts;
  };
  std::ostream& out_;
  BagCompression compression_;
  std::size_t chunk_bytes_;
  std::vector<BagConnection> connections_;
  std::vector<bool> connection_written_;  ///< its record is in some chunk already
  std::vector<std::uint8_t> chunk_;       ///< uncompressed records of the open chunk
  std::map<std::uint32_t, std::vector<IndexEntry>> chunk_index_;
  std::uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  std::vector<ChunkInfo> chunk_infos_;
  bool closed_ = false;
};

[[nodiscard]] std::string_view toString(BagCompression compression);
[[nodiscard]] Expected<BagCompression> parseBagCompression(std::string_view name);

}  // namespace sonomap::io::detail
