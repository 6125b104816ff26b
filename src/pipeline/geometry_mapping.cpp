#include "sonomap/pipeline/geometry_mapping.hpp"

#include <algorithm>
#include <chrono>
#include <optional>

#include "session_options_of.hpp"
#include "sonomap/pipeline/mapping_session.hpp"

namespace sonomap::pipeline {
namespace {
double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}
}  // namespace

CloudLabeler groundTruthLabeler() {
  return [](const Frame& frame, PointCloud& cloud_S) -> Status {
    if (frame.categories.empty()) {
      return makeError("{}: frame {} has no ground-truth categories", frame.source, frame.index);
    }
    if (cloud_S.pixel_index.size() != cloud_S.points.size()) {
      return makeError("{}: frame {}: the cloud has no pixel index", frame.source, frame.index);
    }
    const std::size_t pixels = frame.categories.size();
    cloud_S.categories.resize(cloud_S.points.size());
    for (std::size_t i = 0; i < cloud_S.points.size(); ++i) {
      const std::uint32_t pixel = cloud_S.pixel_index[i];
      cloud_S.categories[i] = pixel < pixels ? frame.categories.data()[pixel] : kUnknownLabel;
    }
    return {};
  };
}

Expected<WorldScan> frameToWorldScan(const Frame& frame, const io::CloudOptions& options,
                                     const CloudLabeler& labeler) {
  LabelFinisher none;
  return frameToWorldScan(
      frame, options,
      [&labeler](const Frame& f, PointCloud& cloud_S) -> Expected<LabelFinisher> {
        if (labeler) {
          if (const Status s = labeler(f, cloud_S); !s) return s.error();
        }
        return LabelFinisher{};
      },
      &none);
}

Expected<WorldScan> frameToWorldScan(const Frame& frame, const io::CloudOptions& options,
                                     const StagedCloudLabeler& labeler, LabelFinisher* finisher) {
  WorldScan scan;
  scan.frame_index = frame.index;
  auto cloud_S = io::depthToCloud(frame, options, &scan.cloud_stats);
  if (!cloud_S) return cloud_S.error();
  if (labeler) {
    auto second = labeler(frame, *cloud_S);
    if (!second) return second.error();
    *finisher = std::move(second).value();
  }
  scan.cloud_W = io::transformCloud(*cloud_S, frame.T_W_S);
  scan.origin_W = frame.T_W_S.translation().cast<float>();
  scan.camera_up_W = -frame.T_W_S.linear().col(1);
  return scan;
}

Status PoseJumpGuard::check(const WorldScan& scan, const MapGuard& guard) {
  if (previous_W_ && guard.max_pose_jump_m > 0) {
    const double jump_m = (scan.origin_W - *previous_W_).cast<double>().norm();
    if (!(jump_m <= guard.max_pose_jump_m)) {
      return makeError(
          "frame {}: the sensor moved {:.6g} m since frame {} (at most {:g} m between frames): "
          "its pose is probably wrong (a unit, or a corrupt pose file)",
          scan.frame_index, jump_m, previous_index_, guard.max_pose_jump_m);
    }
  }
  previous_W_ = scan.origin_W;
  previous_index_ = scan.frame_index;
  return {};
}

Status checkExtent(const WorldScan& scan, const MapGuard& guard) {
  if (!guard.extent_W) return {};
  const Eigen::AlignedBox3d& box = *guard.extent_W;
  const auto outside = [&box](const Eigen::Vector3f& p) { return !box.contains(p.cast<double>()); };
  const auto describe = [&box](const Eigen::Vector3f& p) {
    return fmt::format(
        "({:.2f}, {:.2f}, {:.2f}) m lies outside the map extent [{:.2f}, {:.2f}, "
        "{:.2f}] .. [{:.2f}, {:.2f}, {:.2f}] m (map.extent_m)",
        p.x(), p.y(), p.z(), box.min().x(), box.min().y(), box.min().z(), box.max().x(),
        box.max().y(), box.max().z());
  };
  if (outside(scan.origin_W)) {
    return makeError("frame {}: the sensor origin {}", scan.frame_index, describe(scan.origin_W));
  }
  for (std::size_t i = 0; i < scan.cloud_W.points.size(); ++i) {
    const Eigen::Vector3f& p = scan.cloud_W.points[i];
    if (p.allFinite() && outside(p)) {
      return makeError("frame {}: point {} at {}", scan.frame_index, i, describe(p));
    }
  }
  return {};
}

Status checkMemory(const map::VoxelMap& map, const MapGuard& guard, std::size_t frame_index) {
  if (guard.max_memory_bytes == 0) return {};
  // The buffers a scan keeps (ray list, bit grids) are memory of the run too.
  const std::size_t bytes = map.memoryBytes() + map.scratchBytes();
  if (bytes <= guard.max_memory_bytes) return {};
  constexpr double kMiB = 1024.0 * 1024.0;
  return makeError(
      "frame {}: the map uses {:.2f} MiB, above the limit of {:.2f} MiB (map.max_memory_mib); "
      "use a coarser resolution, a max range, a map extent or a higher limit",
      frame_index, static_cast<double>(bytes) / kMiB,
      static_cast<double>(guard.max_memory_bytes) / kMiB);
}

Expected<FrameRange> clipRange(const FrameRange& range, std::size_t size) {
  FrameRange clipped{range.first, std::min(range.last, size)};
  if (clipped.first >= clipped.last) {
    return makeError("frames {}:{} select nothing: the dataset has {} frames (0:{})", range.first,
                     range.last == std::numeric_limits<std::size_t>::max()
                         ? std::string()
                         : std::to_string(range.last),
                     size, size);
  }
  return clipped;
}

Expected<GeometryMappingStats> mapGeometry(const io::FrameSource& source, map::VoxelMap& map,
                                           const GeometryMappingOptions& options,
                                           const ProgressCallback& progress) {
  auto range = clipRange(options.frames, source.size());
  if (!range) return range.error();
  const auto wall_start = std::chrono::steady_clock::now();
  MappingSession session(std::move(map), sessionOptionsOf(options, *range, progress));
  double read_s = 0.0;
  const Status fed = replay(source, *range, session, 0.0, &read_s);
  auto stats = session.finish();
  map = session.takeMap();
  if (!stats) return stats.error();
  if (!fed) return fed.error();
  stats->offline.load_s += read_s;
  stats->offline.wall_s = secondsSince(wall_start);
  return stats->offline;
}

}  // namespace sonomap::pipeline
