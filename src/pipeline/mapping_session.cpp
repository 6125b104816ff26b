#include "sonomap/pipeline/mapping_session.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <deque>
#include <thread>

namespace sonomap::pipeline {
namespace {

using Clock = std::chrono::steady_clock;

double msBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}
double secondsSince(Clock::time_point start) { return msBetween(start, Clock::now()) / 1e3; }

}  // namespace

struct MappingSession::Arrival {
  Frame frame;
  std::size_t position = 0;
  Clock::time_point arrived;
};

// The caller -> mapper queue: bounded; a full queue drops its oldest frame (a live sensor does not
// wait), unless the session was told to wait for room.
class MappingSession::RealtimeQueue {
 public:
  RealtimeQueue(std::size_t capacity, bool drop_when_full)
      : capacity_(capacity), drop_when_full_(drop_when_full) {}

  // False once the mapper stopped (the frame is not queued).
  bool push(Arrival a) {
    std::unique_lock lock(mutex_);
    if (!drop_when_full_) {
      space_.wait(lock, [&] { return items_.size() < capacity_ || stopped_; });
    } else if (items_.size() >= capacity_) {
      items_.pop_front();
      ++dropped_;
    }
    if (stopped_) return false;
    items_.push_back(std::move(a));
    ready_.notify_one();
    return true;
  }
  void close() {
    std::lock_guard lock(mutex_);
    closed_ = true;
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
  std::size_t dropped() const { return dropped_; }

 private:
  std::mutex mutex_;
  std::condition_variable ready_, space_;
  std::deque<Arrival> items_;
  std::size_t capacity_;
  bool drop_when_full_;
  bool closed_ = false;
  bool stopped_ = false;
  std::atomic<std::size_t> dropped_{0};
};

// One keyframe in flight: the worker labels cloud_S; the mapper then adds those labels to the
// voxels of the same points (cloud_W keeps the frame's world-frame points in the same order).
struct MappingSession::KeyframeJob {
  Frame frame;
  PointCloud cloud_S;
  PointCloud cloud_W;
  Eigen::Vector3f origin_W = Eigen::Vector3f::Zero();
  Clock::time_point arrived;
  double labelling_ms = 0.0;
  Status status;
};

class MappingSession::SegmentationWorker {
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
  SegmentationWorker(const SegmentationWorker&) = delete;
  SegmentationWorker& operator=(const SegmentationWorker&) = delete;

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

MappingSession::MappingSession(map::VoxelMap map, SessionOptions options)
    : map_(std::move(map)), options_(std::move(options)) {
  stats_.realtime = options_.realtime;
  if (!options_.realtime) return;
  if (options_.queue_capacity == 0) {
    fail(makeError("realtime: queue capacity must be >= 1"));
    return;
  }
  queue_ = std::make_unique<RealtimeQueue>(options_.queue_capacity, options_.drop_when_full);
  worker_ = std::make_unique<SegmentationWorker>(options_.labeler);
  mapper_ = std::thread([this] { runMapper(); });
}

MappingSession::~MappingSession() {
  if (integrating_.valid()) integrating_.wait();
  if (queue_) {
    queue_->stop();
    queue_->close();
  }
  if (mapper_.joinable()) mapper_.join();
  worker_.reset();
}

void MappingSession::fail(Error error) {
  std::lock_guard lock(state_mutex_);
  if (!failure_) failure_ = std::move(error);
}

std::optional<Error> MappingSession::failure() const {
  std::lock_guard lock(state_mutex_);
  return failure_;
}

Status MappingSession::addFrame(Frame frame) {
  if (result_) return makeError("mapping session: frame {} added after finish()", frame.index);
  if (auto f = failure()) return *f;
  if (!wall_start_) wall_start_ = Clock::now();
  const std::size_t position = options_.first_position + added_++;
  return options_.realtime ? addRealtime(std::move(frame), position)
                           : addOffline(std::move(frame), position);
}

Status MappingSession::addOffline(Frame frame, std::size_t position) {
  // Labels and back-projection of this frame overlap the integration of the previous one.
  // With a staged labeler only its first stage (the network) runs here; the second (CRF, point
  // labels) runs before the integration on the session's thread, beside the next network.
  const auto start = Clock::now();
  LabelFinisher finisher;
  Expected<WorldScan> scan =
      options_.staged_labeler
          ? frameToWorldScan(frame, options_.cloud, options_.staged_labeler, &finisher)
          : frameToWorldScan(frame, options_.cloud, options_.labeler);
  stats_.offline.load_s += secondsSince(start);
  if (integrating_.valid()) integrating_.get();
  if (auto f = failure()) return *f;
  Status guarded = scan ? checkExtent(*scan, options_.guard) : Status(scan.error());
  if (guarded) guarded = pose_jumps_.check(*scan, options_.guard);
  if (!guarded) {
    fail(guarded.error());
    return guarded;
  }
  integrating_ = std::async(std::launch::async, [this, s = std::move(*scan), position,
                                                 finish = std::move(finisher)]() mutable {
    if (finish) {
      if (const Status labelled = finish(s.cloud_W); !labelled) {
        fail(labelled.error());
        return;
      }
    }
    integrateOffline(std::move(s), position);
  });
  return {};
}

void MappingSession::integrateOffline(WorldScan scan, std::size_t position) {
  GeometryMappingStats& stats = stats_.offline;
  const auto start = Clock::now();
  map::ScanStats s;
  {
    std::lock_guard lock(map_mutex_);
    s = map_.integrateScan(scan.origin_W, scan.cloud_W, options_.integration);
  }
  stats.integrate_s += secondsSince(start);
  ++stats.frames;
  stats.camera_up_sum_W += scan.camera_up_W;
  if (scan.cloud_W.points.empty()) ++stats.frames_without_points;
  stats.points += s.points - s.skipped_nonfinite;
  stats.skipped_nonfinite += s.skipped_nonfinite;
  stats.invalid_depth += scan.cloud_stats.invalid_depth;
  stats.out_of_depth_range += scan.cloud_stats.out_of_range;
  Status after = checkMemory(map_, options_.guard, scan.frame_index);
  if (after && options_.after_frame &&
      stats.frames % std::max<std::size_t>(options_.after_frame_every, 1) == 0) {
    after = options_.after_frame(position + 1, map_);
  }
  if (!after) {
    fail(after.error());
    return;
  }
  if (options_.progress) options_.progress(stats.frames, options_.frames_expected);
}

Status MappingSession::addRealtime(Frame frame, std::size_t position) {
  ++stats_.live.frames_offered;
  if (!queue_->push({std::move(frame), position, Clock::now()})) {
    if (auto f = failure()) return *f;
    return makeError("mapping session: the mapper has stopped");
  }
  return {};
}

void MappingSession::applyLabels(KeyframeJob& job) {
  if (!job.status) {
    fail(job.status.error());
    return;
  }
  RealtimeStats& stats = stats_.live;
  job.cloud_W.categories = std::move(job.cloud_S.categories);
  job.cloud_W.label_weights = std::move(job.cloud_S.label_weights);
  {
    std::lock_guard lock(map_mutex_);
    stats.labels_added +=
        map_.addLabels(job.origin_W, job.cloud_W, options_.integration.max_range_m);
  }
  ++stats.keyframes_labelled;
  stats.labelling_ms.push_back(job.labelling_ms);
  stats.label_latency_ms.push_back(msBetween(job.arrived, Clock::now()));
}

void MappingSession::runMapper() {
  RealtimeStats& stats = stats_.live;
  KeyframeSelector selector(options_.keyframes);
  PoseJumpGuard pose_jumps;
  const auto stop = [&](const Error& error) { fail(error); };
  while (!failure()) {
    std::optional<Arrival> arrival = queue_->pop();
    if (!arrival) break;
    if (auto done = worker_->take(false)) applyLabels(*done);
    if (failure()) break;

    const auto start = Clock::now();
    Frame& frame = arrival->frame;
    auto cloud_S = io::depthToCloud(frame, options_.cloud);
    if (!cloud_S) {
      stop(cloud_S.error());
      break;
    }
    // With a labeler, labels come from keyframes only, even where a frame carries categories.
    if (options_.labeler) cloud_S->categories.clear();
    WorldScan scan;
    scan.frame_index = frame.index;
    scan.origin_W = frame.T_W_S.translation().cast<float>();
    scan.cloud_W = io::transformCloud(*cloud_S, frame.T_W_S);
    Status guarded = checkExtent(scan, options_.guard);
    if (guarded) guarded = pose_jumps.check(scan, options_.guard);
    if (!guarded) {
      stop(guarded.error());
      break;
    }
    map::ScanStats s;
    {
      std::lock_guard lock(map_mutex_);
      s = map_.integrateScan(scan.origin_W, scan.cloud_W, options_.integration);
    }
    stats.geometry_ms.push_back(msBetween(start, Clock::now()));
    stats.points += s.points - s.skipped_nonfinite;
    ++stats.frames_integrated;
    stats.camera_up_sum_W += -frame.T_W_S.linear().col(1);

    const bool keyframe = options_.labeler && selector.due(frame.T_W_S) && worker_->idle();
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
      worker_->submit(std::move(job));
    }
    Status after = checkMemory(map_, options_.guard, scan.frame_index);
    if (after && options_.after_frame &&
        stats.frames_integrated % std::max<std::size_t>(options_.after_frame_every, 1) == 0) {
      // A checkpoint must not miss labels already computed: wait for the keyframe in flight.
      if (auto done = worker_->take(true)) applyLabels(*done);
      after = options_.after_frame(arrival->position + 1, map_);
    }
    if (!after) {
      stop(after.error());
      break;
    }
    if (options_.progress) {
      options_.progress(stats.frames_integrated + queue_->dropped(), options_.frames_expected);
    }
  }
  queue_->stop();
  if (auto done = worker_->take(true)) applyLabels(*done);
}

map::VoxelMap MappingSession::snapshot() const {
  std::lock_guard lock(map_mutex_);
  return map_.copy();
}

Expected<SessionStats> MappingSession::finish() {
  if (result_) return *result_;
  if (integrating_.valid()) integrating_.get();
  if (queue_) {
    queue_->close();
    if (mapper_.joinable()) mapper_.join();
    worker_.reset();
  }
  SessionStats& s = stats_;
  s.frames_added = added_;
  s.wall_s = wall_start_ ? secondsSince(*wall_start_) : 0.0;
  if (options_.realtime) {
    s.live.frames_dropped = queue_ ? queue_->dropped() : 0;
    s.live.wall_s = s.wall_s;
    s.frames_integrated = s.live.frames_integrated;
    s.points = s.live.points;
    s.camera_up_sum_W = s.live.camera_up_sum_W;
  } else {
    s.offline.wall_s = s.wall_s;
    s.frames_integrated = s.offline.frames;
    s.points = s.offline.points;
    s.camera_up_sum_W = s.offline.camera_up_sum_W;
  }
  if (auto f = failure()) {
    result_ = Expected<SessionStats>(*f);
  } else {
    result_ = Expected<SessionStats>(s);
  }
  return *result_;
}

Status replay(const io::FrameSource& source, const FrameRange& range, MappingSession& session,
              double sensor_rate_hz, double* read_s) {
  auto clipped = clipRange(range, source.size());
  if (!clipped) return clipped.error();
  if (!(sensor_rate_hz >= 0.0) || !std::isfinite(sensor_rate_hz)) {
    return makeError("replay: sensor rate {} Hz must be finite and >= 0", sensor_rate_hz);
  }
  const bool paced = sensor_rate_hz > 0.0;
  const auto period = paced ? std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(1.0 / sensor_rate_hz))
                            : Clock::duration::zero();
  const auto start = Clock::now();
  for (std::size_t position = clipped->first; position < clipped->last; ++position) {
    if (paced) {
      std::this_thread::sleep_until(start + period * static_cast<long>(position - clipped->first));
    }
    const auto read_start = Clock::now();
    Expected<Frame> frame = source.read(position);
    if (read_s) *read_s += secondsSince(read_start);
    if (!frame) return frame.error();
    if (Status s = session.addFrame(std::move(*frame)); !s) return s;
  }
  return {};
}

}  // namespace sonomap::pipeline
