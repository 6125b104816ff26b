#pragma once
// What an allocation really costs on the heap, for memory counts that match the allocator's
// own view (mallinfo2): glibc's malloc on 64-bit hands out chunks of the request plus an 8-byte
// header, rounded up to 16 bytes, at least 32; requests beyond its mmap threshold (128 KiB by
// default) get whole pages.

#include <cstddef>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <vector>

namespace sonomap::map::detail {

[[nodiscard]] constexpr std::size_t heapBytes(std::size_t request_bytes) {
  if (request_bytes == 0) return 0;
  constexpr std::size_t kMmapThreshold = std::size_t{128} * 1024;
  constexpr std::size_t kPage = 4096;
  if (request_bytes + 8 >= kMmapThreshold) return (request_bytes + 8 + kPage - 1) / kPage * kPage;
  const std::size_t chunk = (request_bytes + 8 + 15) / 16 * 16;
  return chunk < 32 ? 32 : chunk;
}

template <typename T>
[[nodiscard]] std::size_t heapBytes(const std::vector<T>& v) {
  return heapBytes(v.capacity() * sizeof(T));
}

/// An unordered_map's bucket array and nodes (libstdc++: next pointer and value; the hash is
/// cached only for hashers that are not noexcept).
template <typename K, typename V, typename H>
[[nodiscard]] std::size_t heapBytes(const std::unordered_map<K, V, H>& m) {
  constexpr bool kCachesHash = !std::is_nothrow_invocable_v<const H&, const K&>;
  constexpr std::size_t kNodeBytes =
      sizeof(void*) + sizeof(std::pair<const K, V>) + (kCachesHash ? sizeof(std::size_t) : 0);
  // A table with one bucket uses a member instead of an allocation.
  const std::size_t buckets =
      m.bucket_count() > 1 ? heapBytes(m.bucket_count() * sizeof(void*)) : 0;
  return buckets + m.size() * heapBytes(kNodeBytes);
}

}  // namespace sonomap::map::detail
