#include "sonomap/pipeline/realtime_mapping.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <thread>

namespace sonomap::pipeline {
namespace {

using Clock = std::chrono::steady_clock;

double msBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

struct Arrival {
  Frame frame;
  std::size_t position = 0;  // in the source
  Clock::time_point arrived;
};

// The sensor -> mapper queue: bounded; a full queue drops its oldest frame (a live sensor does
// not wait), unless `block_when_full` (as-fast-as-possible replay loses nothing).
class FrameQueue {
 public:
  FrameQueue(std::size_t capacity, bool block_when_full)
      : capacity_(capacity), block_when_full_(block_when_full) {}

  // Returns false if the consumer stopped.
  bool push(Arrival a, std::atomic<std::size_t>& dropped) {
    std::unique_lock lock(mutex_);
    if (block_when_full_) {
      space_.wait(lock, [&] { return items_.size() < capacity_ || stopped_; });
    } else if (items_.size() >= capacity_) {
      items_.pop_front();
      ++dropped;
    }
    if (stopped_) return false;
    items_.push_back(std::move(a));
    ready_.notify_one();
    return true;
  }
  void close(std::optional<Error> error) {
    std::lock_guard lock(mutex_);
    closed_ = true;
    error_ = std::move(error);
    ready_.notify_all();
  }
  void stop() {
    std::lock_guard lock(mutex_);
    stopped_ = true;
    space_.notify_all();
  }
  // nullopt once closed and empty.
  std::optional<Arrival> pop() {
    std::unique_lock lock(mutex_);
    ready_.wait(lock, [&] { return !items_.empty() || closed_; });
    if (items_.empty()) return std::nullopt;
    Arrival a = std::move(items_.front());
    items_.pop_front();
    space_.notify_one();
    return a;
  }
  std::optional<Error> error() {
    std::lock_guard lock(mutex_);
    return error_;
  }

 private:
  std::mutex mutex_;
  std::condition_variable ready_, space_;
  std::deque<Arrival> items_;
  std::size_t capacity_;
  bool block_when_full_;
  bool closed_ = false;
  bool stopped_ = false;
  std::optional<Error> error_;
};

// One keyframe in flight: the worker labels cloud_S; the mapper then adds those labels to the
// voxels of the same points (cloud_W keeps the frame's world-frame points in the same order).
struct KeyframeJob {
  Frame frame;
  PointCloud cloud_S;
  PointCloud cloud_W;
  Eigen::Vector3f origin_W = Eigen::Vector3f::Zero();
  Clock::time_point arrived;
  double labelling_ms = 0.0;
  Status status;
};

class SegmentationWorker {
 public:
  explicit SegmentationWorker(const CloudLabeler& labeler)
      : labeler_(labeler), thread_([this] { run(); }) {}
  ~SegmentationWorker() {
    {
      std::lock_guard lock(mutex_);
      quit_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
  bool idle() {
    std::lock_guard lock(mutex_);
    return !job_ && !done_;
  }
  void submit(KeyframeJob job) {
    {
      std::lock_guard lock(mutex_);
      job_ = std::move(job);
    }
    wake_.notify_all();
  }
  // The finished job, if any; `wait` blocks until the one in flight finishes.
  std::optional<KeyframeJob> take(bool wait) {
    std::unique_lock lock(mutex_);
    if (wait) finished_.wait(lock, [&] { return done_.has_value() || !job_; });
    std::optional<KeyframeJob> out = std::move(done_);
    done_.reset();
    return out;
  }

 private:
  void run() {
    std::unique_lock lock(mutex_);
    for (;;) {
      wake_.wait(lock, [&] { return quit_ || job_.has_value(); });
      if (quit_) return;
      KeyframeJob job = std::move(*job_);
      lock.unlock();
      const auto start = Clock::now();
      job.status = labeler_(job.frame, job.cloud_S);
      job.labelling_ms = msBetween(start, Clock::now());
      lock.lock();
      job_.reset();
      done_ = std::move(job);
      finished_.notify_all();
    }
  }

  const CloudLabeler& labeler_;
  std::mutex mutex_;
  std::condition_variable wake_, finished_;
  std::optional<KeyframeJob> job_;
  std::optional<KeyframeJob> done_;
  bool quit_ = false;
  std::thread thread_;  // last: starts after the members it uses exist
};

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
  RealtimeStats stats;
  const std::size_t total = range->last - range->first;

  std::vector<Frame> preloaded;
  if (options.preload) {
    const auto start = Clock::now();
    preloaded.reserve(total);
    for (std::size_t p = range->first; p < range->last; ++p) {
      auto frame = source.read(p);
      if (!frame) return frame.error();
      preloaded.push_back(std::move(*frame));
    }
    stats.preload_s = msBetween(start, Clock::now()) / 1e3;
  }

  const bool paced = options.sensor_rate_hz > 0.0;
  FrameQueue queue(options.queue_capacity, !paced);
  std::atomic<std::size_t> dropped{0};
  std::atomic<std::size_t> offered{0};
  const auto wall_start = Clock::now();
  std::thread sensor([&] {
    const auto period = paced ? std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(1.0 / options.sensor_rate_hz))
                              : Clock::duration::zero();
    for (std::size_t i = 0; i < total; ++i) {
      if (paced) std::this_thread::sleep_until(wall_start + period * static_cast<long>(i));
      Expected<Frame> frame = options.preload ? Expected<Frame>(std::move(preloaded[i]))
                                              : source.read(range->first + i);
      if (!frame) {
        queue.close(frame.error());
        return;
      }
      ++offered;
      if (!queue.push({std::move(*frame), range->first + i, Clock::now()}, dropped)) break;
    }
    queue.close(std::nullopt);
  });

  std::optional<Error> failure;
  {
    SegmentationWorker worker(options.labeler);
    KeyframeSelector selector(options.keyframes);
    const auto applyLabels = [&](KeyframeJob& job) {
      if (!job.status) {
        if (!failure) failure = job.status.error();
        return;
      }
      job.cloud_W.categories = std::move(job.cloud_S.categories);
      job.cloud_W.label_weights = std::move(job.cloud_S.label_weights);
      stats.labels_added +=
          map.addLabels(job.origin_W, job.cloud_W, options.integration.max_range_m);
      ++stats.keyframes_labelled;
      stats.labelling_ms.push_back(job.labelling_ms);
      stats.label_latency_ms.push_back(msBetween(job.arrived, Clock::now()));
    };
    PoseJumpGuard pose_jumps;
    while (!failure) {
      std::optional<Arrival> arrival = queue.pop();
      if (!arrival) break;
      if (auto done = worker.take(false)) applyLabels(*done);
      if (failure) break;

      const auto start = Clock::now();
      Frame& frame = arrival->frame;
      auto cloud_S = io::depthToCloud(frame, options.cloud);
      if (!cloud_S) {
        failure = cloud_S.error();
        break;
      }
      // With a labeler, labels come from keyframes only, even where a frame carries categories.
      if (options.labeler) cloud_S->categories.clear();
      WorldScan scan;
      scan.frame_index = frame.index;
      scan.origin_W = frame.T_W_S.translation().cast<float>();
      scan.cloud_W = io::transformCloud(*cloud_S, frame.T_W_S);
      Status guarded = checkExtent(scan, options.guard);
      if (guarded) guarded = pose_jumps.check(scan, options.guard);
      if (!guarded) {
        failure = guarded.error();
        break;
      }
      const map::ScanStats s = map.integrateScan(scan.origin_W, scan.cloud_W, options.integration);
      stats.geometry_ms.push_back(msBetween(start, Clock::now()));
      stats.points += s.points - s.skipped_nonfinite;
      ++stats.frames_integrated;
      stats.camera_up_sum_W += -frame.T_W_S.linear().col(1);

      const bool keyframe = options.labeler && selector.due(frame.T_W_S) && worker.idle();
      selector.advance();
      if (keyframe) {
        selector.accept(frame.T_W_S);
        ++stats.keyframes;
        stats.keyframe_positions.push_back(arrival->position);
        KeyframeJob job;
        job.cloud_S = std::move(*cloud_S);
        job.cloud_W = std::move(scan.cloud_W);
        job.origin_W = scan.origin_W;
        job.arrived = arrival->arrived;
        job.frame = std::move(frame);
        worker.submit(std::move(job));
      }
      Status after = checkMemory(map, options.guard, scan.frame_index);
      if (after && options.after_frame &&
          stats.frames_integrated % std::max<std::size_t>(options.after_frame_every, 1) == 0) {
        // A checkpoint must not miss labels already computed: wait for the keyframe in flight.
        if (auto done = worker.take(true)) applyLabels(*done);
        after = options.after_frame(arrival->position + 1, map);
      }
      if (!after) {
        failure = after.error();
        break;
      }
      if (progress) progress(stats.frames_integrated + dropped, total);
    }
    queue.stop();
    if (auto done = worker.take(true)) applyLabels(*done);
  }
  sensor.join();
  stats.wall_s = msBetween(wall_start, Clock::now()) / 1e3;
  stats.frames_offered = offered;
  stats.frames_dropped = dropped;
  if (!failure) failure = queue.error();
  if (failure) return *failure;
  return stats;
}

}  // namespace sonomap::pipeline
