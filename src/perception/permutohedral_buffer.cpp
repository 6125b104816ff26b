// The per-thread block pool behind RecyclingAllocator.

#include <algorithm>
#include <bit>
#include <cstdlib>
#include <utility>
#include <vector>

#include "sonomap/perception/permutohedral_lattice.hpp"

namespace sonomap::perception::detail {
namespace {

constexpr std::size_t kMinPooledBytes = std::size_t{64} << 10;   // smaller: plain new
constexpr std::size_t kMaxPooledBytes = std::size_t{512} << 20;  // total kept per thread
constexpr std::size_t kMaxPooledBlocks = 64;
constexpr std::align_val_t kAlignment{64};

// Size classes are powers of two, so deallocate (which only knows the requested size) finds
// the block's real size again.
std::size_t blockSize(std::size_t bytes) { return std::bit_ceil(bytes); }

struct Pool {
  std::vector<std::pair<std::size_t, void*>> blocks;  // (block size, block)
  std::size_t bytes = 0;
  ~Pool();
};

// Trivially destructible, so it is still readable while other thread_local objects (or
// statics holding recycled vectors) are destroyed after the pool.
thread_local bool pool_gone = false;
thread_local Pool pool;

Pool::~Pool() {
  // Unsized aligned deletes throughout: clang 14 (the fuzz build) declares the sized ones only
  // with -fsized-deallocation, and the unsized form is valid for any aligned new.
  for (const auto& entry : blocks) ::operator delete(entry.second, kAlignment);
  blocks.clear();
  pool_gone = true;
}

}  // namespace

void* recycledAllocate(std::size_t bytes) {
  if (bytes < kMinPooledBytes) return ::operator new(std::max<std::size_t>(bytes, 1), kAlignment);
  const std::size_t size = blockSize(bytes);
  if (!pool_gone) {
    for (std::size_t i = 0; i < pool.blocks.size(); ++i) {
      if (pool.blocks[i].first != size) continue;
      void* block = pool.blocks[i].second;
      pool.blocks[i] = pool.blocks.back();
      pool.blocks.pop_back();
      pool.bytes -= size;
      return block;
    }
  }
  return ::operator new(size, kAlignment);
}

void recycledFree(void* p, std::size_t bytes) noexcept {
  if (p == nullptr) return;
  if (bytes < kMinPooledBytes) {
    ::operator delete(p, kAlignment);
    return;
  }
  const std::size_t size = blockSize(bytes);
  if (pool_gone || pool.bytes + size > kMaxPooledBytes || pool.blocks.size() >= kMaxPooledBlocks) {
    ::operator delete(p, kAlignment);
    return;
  }
  try {
    pool.blocks.emplace_back(size, p);
    pool.bytes += size;
  } catch (...) {  // no memory for the bookkeeping: just free the block
    ::operator delete(p, kAlignment);
  }
}

}  // namespace sonomap::perception::detail
