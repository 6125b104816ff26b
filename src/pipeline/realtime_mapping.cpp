#include "sonomap/pipeline/realtime_mapping.hpp"

#include <algorithm>
#include <chrono>
#include <thread>

#include "session_options_of.hpp"
#include "sonomap/pipeline/mapping_session.hpp"

namespace sonomap::pipeline {
namespace {
using Clock = std::chrono::steady_clock;
}  // namespace

double median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  const auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  return *mid;
}

double RealtimeStats::geometryFps() const {
  return wall_s > 0.0 ? static_cast<double>(frames_integrated) / wall_s : 0.0;
}
double RealtimeStats::keyframeHz() const {
  return wall_s > 0.0 ? static_cast<double>(keyframes_labelled) / wall_s : 0.0;
}

Expected<RealtimeStats> mapRealtime(const io::FrameSource& source, map::VoxelMap& map,
                                    const RealtimeOptions& options,
                                    const ProgressCallback& progress) {
  auto range = clipRange(options.frames, source.size());
  if (!range) return range.error();
  if (options.queue_capacity == 0) return makeError("realtime: queue capacity must be >= 1");
  if (!(options.sensor_rate_hz >= 0.0)) {
    return makeError("realtime: sensor rate {} Hz must be >= 0", options.sensor_rate_hz);
  }
  const std::size_t total = range->last - range->first;
  std::vector<Frame> preloaded;
  double preload_s = 0.0;
  if (options.preload) {
    const auto start = Clock::now();
    preloaded.reserve(total);
    for (std::size_t p = range->first; p < range->last; ++p) {
      auto frame = source.read(p);
      if (!frame) return frame.error();
      preloaded.push_back(std::move(*frame));
    }
    preload_s = std::chrono::duration<double>(Clock::now() - start).count();
  }

  const bool paced = options.sensor_rate_hz > 0.0;
  SessionOptions session_options = sessionOptionsOf(options, *range, progress);
  session_options.realtime = true;
  session_options.keyframes = options.keyframes;
  session_options.queue_capacity = options.queue_capacity;
  session_options.drop_when_full = paced;
  MappingSession session(std::move(map), std::move(session_options));

  // This thread is the sensor: it delivers frames at the sensor rate.
  Status fed;
  if (options.preload) {
    const auto period = paced ? std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(1.0 / options.sensor_rate_hz))
                              : Clock::duration::zero();
    const auto start = Clock::now();
    for (std::size_t i = 0; i < total && fed; ++i) {
      if (paced) std::this_thread::sleep_until(start + period * static_cast<long>(i));
      fed = session.addFrame(std::move(preloaded[i]));
    }
  } else {
    fed = replay(source, *range, session, options.sensor_rate_hz);
  }
  auto stats = session.finish();
  map = session.takeMap();
  if (!stats) return stats.error();
  if (!fed) return fed.error();
  stats->live.preload_s = preload_s;
  return stats->live;
}

}  // namespace sonomap::pipeline
