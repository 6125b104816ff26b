// VoxelMap::memoryBytes() against the allocator's own view (glibc mallinfo2): the heap bytes in
// use after building a map of real-size scans minus those before must match the count within
// 10 %, with and without the per-scan buffers (scratchBytes).

#include <malloc.h>

#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "sonomap/map/voxel_map.hpp"

namespace sonomap::map {
namespace {

std::size_t heapInUseBytes() {
  const struct mallinfo2 info = mallinfo2();
  return info.uordblks + info.hblkhd;  // small chunks in use + mmapped chunks
}

// A 640x480 depth camera (Kinect intrinsics) inside a 6 x 5 x 3 m room, looking along +x and
// turning by `yaw`: 307200 points on the walls, floor and ceiling, with colors.
PointCloud roomScan(const Eigen::Vector3f& origin, float yaw, std::mt19937& rng) {
  std::normal_distribution<float> noise(0.0f, 0.003f);
  const Eigen::Vector3f lo(-3.0f, -2.5f, -1.5f), hi(3.0f, 2.5f, 1.5f);
  PointCloud cloud;
  cloud.points.reserve(640 * 480);
  cloud.colors.reserve(640 * 480);
  const float c = std::cos(yaw), s = std::sin(yaw);
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const Eigen::Vector3f cam(1.0f, (320.0f - static_cast<float>(u)) / 585.0f,
                                (240.0f - static_cast<float>(v)) / 585.0f);
      const Eigen::Vector3f d(c * cam.x() - s * cam.y(), s * cam.x() + c * cam.y(), cam.z());
      float t = 1e9f;
      for (int a = 0; a < 3; ++a) {
        if (d[a] > 0) t = std::min(t, (hi[a] - origin[a]) / d[a]);
        if (d[a] < 0) t = std::min(t, (lo[a] - origin[a]) / d[a]);
      }
      cloud.points.push_back(origin + (t + noise(rng)) * d);
      cloud.colors.push_back({static_cast<std::uint8_t>(u), static_cast<std::uint8_t>(v), 128});
    }
  }
  return cloud;
}

void expectWithinTenPercent(std::size_t counted, std::size_t allocated, const char* what) {
  const double ratio = static_cast<double>(counted) / static_cast<double>(allocated);
  std::printf("%s: counted %zu bytes, allocator %zu (ratio %.4f)\n", what, counted, allocated,
              ratio);
  EXPECT_NEAR(ratio, 1.0, 0.1) << what << ": counted " << counted << " bytes, the allocator "
                               << allocated;
}

TEST(MapMemory, MemoryBytesMatchesTheAllocator) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  // The sanitizers replace malloc: mallinfo2() no longer sees the map's allocations.
  GTEST_SKIP() << "mallinfo2 does not count allocations under a sanitizer's allocator";
#endif
  for (const double resolution : {0.05, 0.02}) {
    std::mt19937 rng(1);
    std::vector<PointCloud> scans;
    std::vector<Eigen::Vector3f> origins;
    for (int i = 0; i < 4; ++i) {
      origins.emplace_back(-1.0f + 0.5f * static_cast<float>(i), 0.2f, 0.1f);
      scans.push_back(roomScan(origins.back(), 0.6f * static_cast<float>(i), rng));
    }
    const std::size_t before = heapInUseBytes();
    {
      VoxelMap m(MapOptions{resolution, {}});
      for (std::size_t i = 0; i < scans.size(); ++i) m.integrateScan(origins[i], scans[i]);
      const MapStats stats = m.stats();
      ASSERT_GT(stats.occupied_voxels, 10000u);
      // The map object itself is on the stack; its heap part is the rest of memoryBytes().
      const std::size_t heap = m.memoryBytes() - sizeof(VoxelMap);
      expectWithinTenPercent(heap + m.scratchBytes(), heapInUseBytes() - before, "map and scratch");
      m.releaseScratch();
      const std::size_t scratch_left = m.scratchBytes();  // the empty integrator
      expectWithinTenPercent(heap + scratch_left, heapInUseBytes() - before, "map alone");
      // The log-odds layer is there: every observed voxel costs at least its float.
      EXPECT_GT(heap, stats.observed_voxels * sizeof(float) +
                          stats.attribute_voxels * sizeof(VoxelAttributes));
    }
    // glibc's per-thread cache keeps some freed small chunks, which mallinfo2 counts as in use.
    EXPECT_LE(heapInUseBytes(), before + 512 * 1024) << "the map freed everything";
  }
}

}  // namespace
}  // namespace sonomap::map
