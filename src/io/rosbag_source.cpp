#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <system_error>

#include <fmt/format.h>

#include "file_reading.hpp"
#include "ros_messages.hpp"
#include "rosbag_format.hpp"
#include "sonomap/core/atomic_file.hpp"
#include "sonomap/io/ros_image.hpp"
#include "sonomap/io/rosbag.hpp"
#include "sonomap/io/tum_rgbd.hpp"

namespace sonomap::io {
namespace {

using detail::BagConnection;
using detail::BagMessageLocation;
using detail::RosMessageType;

/// TF frame ids with and without a leading '/' (tf before tf2 wrote "/world") are one frame.
std::string frameName(std::string_view id) {
  while (id.starts_with('/')) id.remove_prefix(1);
  return std::string(id);
}

double seconds(std::uint64_t ns) {
  return static_cast<double>(ns / 1000000000u) + static_cast<double>(ns % 1000000000u) * 1e-9;
}

std::uint64_t nanoseconds(double s) {
  const double whole = std::floor(s);
  auto sec = static_cast<std::uint64_t>(whole);
  auto nsec = static_cast<std::uint64_t>(std::llround((s - whole) * 1e9));
  if (nsec >= 1000000000u) {
    ++sec;
    nsec -= 1000000000u;
  }
  return sec * 1000000000u + nsec;
}

struct ImageEntry {
  std::uint64_t stamp_ns = 0;
  std::size_t message_index = 0;  ///< among the topic's messages, in file order
  BagMessageLocation location;
};

/// One TF edge: the pose of a child frame in its parent over time.
struct TfEdge {
  std::string parent;
  bool is_static = false;
  std::vector<TumPoseSample> samples;  ///< sorted by time after the scan
};

Status checkType(const BagConnection& c, std::initializer_list<const RosMessageType*> types,
                 const std::filesystem::path& bag) {
  for (const RosMessageType* t : types) {
    if (c.type == t->name) {
      if (c.md5sum != t->md5sum && c.md5sum != "*") {
        return makeError(
            "{}: topic {} has type {} with md5 {}, not the standard {} (another "
            "definition of the message)",
            bag.string(), c.topic, c.type, c.md5sum, t->md5sum);
      }
      return {};
    }
  }
  return makeError("{}: topic {} holds {} messages, expected {}", bag.string(), c.topic, c.type,
                   (*types.begin())->name);
}

template <typename Entry>
const Entry* nearestWithin(const std::vector<Entry>& sorted, std::uint64_t stamp_ns,
                           double max_dt_s) {
  return detail::nearestWithin(sorted, stamp_ns, max_dt_s, 1e-9,
                               [](const Entry& e) { return e.stamp_ns; });
}

struct CameraInfoEntry {
  std::uint64_t stamp_ns = 0;
  PinholeIntrinsics K;
  std::size_t message_index = 0;
};

}  // namespace

struct BagSource::Impl {
  std::filesystem::path bag;
  BagOptions options;
  BagStats stats;
  std::vector<std::string> chain;  ///< world first
  struct FrameEntry {
    ImageEntry depth;
    ImageEntry color;
    PinholeIntrinsics K;
    Transform T_W_S = Transform::Identity();
  };
  std::vector<FrameEntry> frames;

  [[nodiscard]] Expected<detail::RosImage> image(const ImageEntry& entry, const std::string& topic,
                                                 std::vector<std::uint8_t>& bytes) const {
    auto read = detail::readBagMessage(bag, entry.location);
    if (!read) return read.error();
    bytes = std::move(*read);
    return detail::decodeRosImage(
        bytes, fmt::format("{}: {} message {}", bag.string(), topic, entry.message_index));
  }
};

bool looksLikeBag(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return false;
  std::ifstream in(path, std::ios::binary);
  char magic[9] = {};
  in.read(magic, sizeof magic);
  return in && std::string_view(magic, sizeof magic) == "#ROSBAG V";
}

BagSource::BagSource(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
BagSource::~BagSource() = default;
std::size_t BagSource::size() const { return impl_->frames.size(); }
const BagStats& BagSource::stats() const { return impl_->stats; }
const std::vector<std::string>& BagSource::frameChain() const { return impl_->chain; }

Expected<std::unique_ptr<BagSource>> BagSource::open(const std::filesystem::path& bag,
                                                     const BagOptions& options) {
  if (!(options.max_association_dt_s >= 0.0) || !(options.max_pose_gap_s > 0.0)) {
    return makeError("{}: bag options need max_association_dt_s >= 0 and max_pose_gap_s > 0",
                     bag.string());
  }
  if (options.depth_topic.empty() || options.color_topic.empty() ||
      options.camera_info_topic.empty()) {
    return makeError("{}: the depth, color and camera_info topics must be named", bag.string());
  }
  auto impl = std::make_unique<Impl>();
  impl->bag = bag;
  impl->options = options;
  std::vector<ImageEntry> depth, color;
  std::vector<CameraInfoEntry> infos;
  std::string depth_frame;
  std::map<std::string, TfEdge> edges;  // by child frame
  std::map<std::string, std::size_t> other_topics;
  std::set<std::uint32_t> checked;  // connections whose type was checked

  const auto visit = [&](const BagConnection& c, std::uint64_t /*record_time_ns*/,
                         const BagMessageLocation& location,
                         std::span<const std::uint8_t> data) -> Status {
    const bool is_tf = c.topic == "/tf" || c.topic == "/tf_static";
    const bool wanted = c.topic == options.depth_topic || c.topic == options.color_topic ||
                        c.topic == options.camera_info_topic || is_tf;
    if (!wanted) {
      ++other_topics[fmt::format("{} ({})", c.topic, c.type)];
      return {};
    }
    if (checked.insert(c.id).second) {
      const Status s =
          is_tf ? checkType(c, {&detail::kRosTfMessage, &detail::kRosTfMessageOld}, bag)
          : c.topic == options.camera_info_topic ? checkType(c, {&detail::kRosCameraInfo}, bag)
                                                 : checkType(c, {&detail::kRosImage}, bag);
      if (!s) return s;
    }
    if (c.topic == options.depth_topic || c.topic == options.color_topic) {
      const bool is_depth = c.topic == options.depth_topic;
      auto& list = is_depth ? depth : color;
      const std::string where =
          fmt::format("{}: {} message {}", bag.string(), c.topic, list.size());
      auto header = detail::decodeRosHeader(data, where);
      if (!header) return header.error();
      if (is_depth && depth_frame.empty()) depth_frame = frameName(header->frame_id);
      list.push_back({header->stamp_ns, list.size(), location});
    } else if (c.topic == options.camera_info_topic) {
      const std::string where =
          fmt::format("{}: {} message {}", bag.string(), c.topic, infos.size());
      auto info = detail::decodeRosCameraInfo(data, where);
      if (!info) return info.error();
      CameraInfoEntry entry;
      entry.stamp_ns = info->header.stamp_ns;
      entry.message_index = infos.size();
      entry.K = {static_cast<int>(info->width),
                 static_cast<int>(info->height),
                 info->K[0],
                 info->K[4],
                 info->K[2],
                 info->K[5]};
      infos.push_back(entry);
    } else {
      const std::string where = fmt::format("{}: {} message", bag.string(), c.topic);
      auto transforms = detail::decodeRosTfMessage(data, where);
      if (!transforms) return transforms.error();
      for (const detail::RosTransform& t : *transforms) {
        const std::string child = frameName(t.child_frame_id);
        const std::string parent = frameName(t.header.frame_id);
        const std::string what = fmt::format("{}: {} transform {} -> {} at {:.9f} s", bag.string(),
                                             c.topic, parent, child, seconds(t.header.stamp_ns));
        if (child.empty() || parent.empty() || child == parent) {
          return makeError("{}: a transform needs two different, named frames", what);
        }
        auto T = rigidTransformFromQuaternion(t.translation, t.rotation, what);
        if (!T) return T.error();
        auto [it, inserted] = edges.try_emplace(child);
        TfEdge& edge = it->second;
        if (inserted) edge.parent = parent;
        if (edge.parent != parent) {
          return makeError("{}: frame {} already has the parent {} (a TF frame has one parent)",
                           what, child, edge.parent);
        }
        ++impl->stats.transforms;
        if (c.topic == "/tf_static") {
          edge.is_static = true;
          edge.samples.assign(1, {seconds(t.header.stamp_ns), *T});
        } else if (!edge.is_static) {
          edge.samples.push_back({seconds(t.header.stamp_ns), *T});
        }
      }
    }
    return {};
  };
  if (Status s = detail::scanBag(bag, visit); !s) return s.error();

  BagStats& stats = impl->stats;
  stats.depth_images = depth.size();
  stats.color_images = color.size();
  stats.camera_infos = infos.size();
  const auto topicsFound = [&] {
    std::string list;
    for (const auto& [name, count] : other_topics) {
      list += fmt::format("{}{} x {}", list.empty() ? "" : ", ", count, name);
    }
    return list.empty() ? std::string("none") : list;
  };
  const auto missing = [&](const char* what, const std::string& topic, const char* flag) {
    return makeError("{}: no {} messages on {} (other topics: {}); name the topic with {}",
                     bag.string(), what, topic, topicsFound(), flag);
  };
  if (depth.empty()) return missing("depth image", options.depth_topic, "--bag-depth-topic");
  if (color.empty()) return missing("color image", options.color_topic, "--bag-color-topic");
  if (infos.empty()) {
    return missing("camera_info", options.camera_info_topic, "--bag-camera-info-topic");
  }

  // The TF chain from the sensor frame up to the world frame.
  const std::string sensor =
      options.sensor_frame.empty() ? depth_frame : frameName(options.sensor_frame);
  const std::string world = frameName(options.world_frame);
  if (sensor.empty()) {
    return makeError(
        "{}: the depth images on {} have no header.frame_id; name the sensor frame "
        "with --bag-sensor-frame",
        bag.string(), options.depth_topic);
  }
  std::vector<const TfEdge*> chain_edges;  // sensor's edge first
  std::vector<std::string> chain{sensor};
  while (chain.back() != world) {
    const auto it = edges.find(chain.back());
    if (it == edges.end()) break;
    if (std::find(chain.begin(), chain.end(), it->second.parent) != chain.end()) {
      return makeError("{}: the TF frames form a loop at {}", bag.string(), it->second.parent);
    }
    chain_edges.push_back(&it->second);
    chain.push_back(it->second.parent);
  }
  if (!world.empty() && chain.back() != world) {
    return makeError(
        "{}: no TF path from the sensor frame {} up to the world frame {} (it ends at "
        "{}); name them with --bag-sensor-frame and --bag-world-frame",
        bag.string(), sensor, world, chain.back());
  }
  if (chain_edges.empty()) {
    std::string known;
    for (const auto& [child, edge] : edges) {
      known += fmt::format("{}{} -> {}", known.empty() ? "" : ", ", edge.parent, child);
    }
    return makeError(
        "{}: no TF transform has the sensor frame {} as child, so there is no pose "
        "(TF edges: {}); name the sensor frame with --bag-sensor-frame",
        bag.string(), sensor, known.empty() ? "none" : known);
  }
  for (auto& [child, edge] : edges) {
    auto& samples = edge.samples;
    std::stable_sort(samples.begin(), samples.end(),
                     [](const TumPoseSample& a, const TumPoseSample& b) {
                       return a.timestamp_s < b.timestamp_s;
                     });
    // A stamp sent twice keeps its last transform.
    std::vector<TumPoseSample> unique;
    for (const TumPoseSample& s : samples) {
      if (!unique.empty() && unique.back().timestamp_s == s.timestamp_s) {
        unique.back() = s;
      } else {
        unique.push_back(s);
      }
    }
    samples = std::move(unique);
  }
  impl->chain.assign(chain.rbegin(), chain.rend());

  const auto by_stamp = [](const auto& a, const auto& b) { return a.stamp_ns < b.stamp_ns; };
  std::stable_sort(depth.begin(), depth.end(), by_stamp);
  std::stable_sort(color.begin(), color.end(), by_stamp);
  std::stable_sort(infos.begin(), infos.end(), by_stamp);
  for (const ImageEntry& d : depth) {
    const ImageEntry* c = nearestWithin(color, d.stamp_ns, options.max_association_dt_s);
    if (c == nullptr) {
      ++stats.skipped_no_color;
      continue;
    }
    const double t_s = seconds(d.stamp_ns);
    Transform T_W_S = Transform::Identity();
    bool posed = true;
    for (const TfEdge* edge : chain_edges) {
      if (edge->is_static) {
        T_W_S = edge->samples.front().T_W_S * T_W_S;
        continue;
      }
      const auto T = interpolatePose(edge->samples, t_s, options.max_pose_gap_s);
      if (!T) {
        posed = false;
        break;
      }
      T_W_S = *T * T_W_S;
    }
    if (!posed) {
      ++stats.skipped_no_pose;
      continue;
    }
    Impl::FrameEntry entry;
    entry.depth = d;
    entry.color = *c;
    entry.K = nearestWithin(infos, d.stamp_ns, std::numeric_limits<double>::infinity())->K;
    entry.T_W_S = T_W_S;
    impl->frames.push_back(entry);
  }
  stats.frames = impl->frames.size();
  if (impl->frames.empty()) {
    return makeError(
        "{}: no usable frames: {} depth images, {} without a color image within {} "
        "s, {} without a TF pose ({} within {} s)",
        bag.string(), stats.depth_images, stats.skipped_no_color, options.max_association_dt_s,
        stats.skipped_no_pose, fmt::join(impl->chain, " -> "), options.max_pose_gap_s);
  }
  return std::unique_ptr<BagSource>(new BagSource(std::move(impl)));
}

namespace {

RosImageView viewOf(const detail::RosImage& m) {
  return {m.width, m.height, m.encoding, m.is_bigendian != 0, m.step, m.data};
}

}  // namespace

Expected<Frame> BagSource::read(std::size_t position) const {
  if (position >= impl_->frames.size()) {
    return makeError("{}: frame position {} is out of range (0..{})", impl_->bag.string(), position,
                     impl_->frames.size() - 1);
  }
  const Impl::FrameEntry& entry = impl_->frames[position];
  const BagOptions& o = impl_->options;
  std::vector<std::uint8_t> bytes;
  const std::string depth_where = fmt::format("{}: {} message {}", impl_->bag.string(),
                                              o.depth_topic, entry.depth.message_index);
  auto depth_msg = impl_->image(entry.depth, o.depth_topic, bytes);
  if (!depth_msg) return depth_msg.error();
  auto depth = depthFromRosImage(viewOf(*depth_msg), depth_where);
  if (!depth) return depth.error();
  auto color_msg = impl_->image(entry.color, o.color_topic, bytes);
  if (!color_msg) return color_msg.error();
  const std::string color_where = fmt::format("{}: {} message {}", impl_->bag.string(),
                                              o.color_topic, entry.color.message_index);
  auto color = colorFromRosImage(viewOf(*color_msg), color_where);
  if (!color) return color.error();
  if (color->width() != depth->width() || color->height() != depth->height()) {
    return makeError("{}: color image is {}x{} but the depth image ({}) is {}x{}", color_where,
                     color->width(), color->height(), depth_where, depth->width(), depth->height());
  }
  if (entry.K.width_px != depth->width() || entry.K.height_px != depth->height()) {
    return makeError("{}: {} is for {}x{} images, but the depth image is {}x{}", depth_where,
                     o.camera_info_topic, entry.K.width_px, entry.K.height_px, depth->width(),
                     depth->height());
  }
  auto K = detail::intrinsicsForImage(
      entry.K, depth->width(), depth->height(),
      fmt::format("{}: {}", impl_->bag.string(), o.camera_info_topic), depth_where);
  if (!K) return K.error();
  Frame frame;
  frame.index = entry.depth.message_index;
  frame.timestamp_s = seconds(entry.depth.stamp_ns);
  frame.source = depth_where;
  frame.T_W_S = entry.T_W_S;
  frame.intrinsics = *K;
  frame.depth_m = std::move(*depth);
  frame.color = std::move(*color);
  return frame;
}

std::string BagSource::description() const {
  const BagStats& s = impl_->stats;
  return fmt::format(
      "ROS bag {}, {} frames ({} depth images; {} skipped without color, {} without pose; poses "
      "{})",
      impl_->bag.string(), s.frames, s.depth_images, s.skipped_no_color, s.skipped_no_pose,
      fmt::join(impl_->chain, " -> "));
}

Status writeBag(const FrameSource& source, const std::filesystem::path& bag,
                const BagWriteOptions& options) {
  const std::size_t last = std::min(options.last, source.size());
  if (options.first >= last) {
    return makeError("{}: no frames to write (positions {}..{} of {})", bag.string(), options.first,
                     options.last, source.size());
  }
  const BagOptions& topics = options.topics;
  const std::string world = topics.world_frame.empty() ? "world" : topics.world_frame;
  const std::string sensor = topics.sensor_frame.empty() ? "camera" : topics.sensor_frame;
  return writeFileAtomically(bag, [&](std::ostream& out) -> Status {
    detail::BagWriter writer(out, options.compression);
    const auto connection = [&](const std::string& topic, const RosMessageType& type) {
      return writer.addConnection(topic, std::string(type.name), std::string(type.md5sum),
                                  std::string(type.definition));
    };
    const std::uint32_t tf = connection("/tf", detail::kRosTfMessage);
    const std::uint32_t depth_c = connection(topics.depth_topic, detail::kRosImage);
    const std::uint32_t color_c = connection(topics.color_topic, detail::kRosImage);
    const std::uint32_t info_c = connection(topics.camera_info_topic, detail::kRosCameraInfo);
    std::uint64_t previous_ns = 0;
    for (std::size_t position = options.first; position < last; ++position) {
      auto frame = source.read(position);
      if (!frame) return frame.error();
      if (frame->depth_m.empty() || frame->color.empty()) {
        return makeError("{}: frame {} has no depth or color image (a bag holds RGB-D images)",
                         frame->source, frame->index);
      }
      if (!std::isfinite(frame->timestamp_s) || frame->timestamp_s < 0.0 ||
          frame->timestamp_s >= 4294967296.0) {
        return makeError("{}: timestamp {} s does not fit a ROS time", frame->source,
                         frame->timestamp_s);
      }
      const std::uint64_t stamp_ns = nanoseconds(frame->timestamp_s);
      if (position > options.first && stamp_ns <= previous_ns) {
        return makeError("{}: timestamp {:.9f} s is not after the previous frame's", frame->source,
                         frame->timestamp_s);
      }
      previous_ns = stamp_ns;
      const int w = frame->depth_m.width(), h = frame->depth_m.height();
      detail::RosHeader header{static_cast<std::uint32_t>(position - options.first), stamp_ns,
                               sensor};

      detail::RosTransform pose;
      pose.header = {header.seq, stamp_ns, world};
      pose.child_frame_id = sensor;
      pose.translation = frame->T_W_S.translation();
      pose.rotation = Eigen::Quaterniond(frame->T_W_S.rotation());
      if (Status s = writer.write(tf, stamp_ns, detail::encodeRosTfMessage({pose})); !s) return s;

      std::vector<std::uint8_t> pixels;
      detail::RosImage depth;
      depth.header = header;
      depth.height = static_cast<std::uint32_t>(h);
      depth.width = static_cast<std::uint32_t>(w);
      if (options.depth_encoding == BagDepthEncoding::k16UC1) {
        depth.encoding = "16UC1";
        depth.step = depth.width * 2;
        pixels.resize(std::size_t{depth.step} * depth.height);
        for (std::size_t i = 0; i < frame->depth_m.size(); ++i) {
          const double mm = std::round(double{frame->depth_m.data()[i]} * 1000.0);
          const auto raw = static_cast<std::uint16_t>(mm >= 1.0 && mm <= 65534.0 ? mm : 0.0);
          std::memcpy(pixels.data() + 2 * i, &raw, 2);
        }
      } else {
        depth.encoding = "32FC1";
        depth.step = depth.width * 4;
        pixels.resize(std::size_t{depth.step} * depth.height);
        for (std::size_t i = 0; i < frame->depth_m.size(); ++i) {
          float z = frame->depth_m.data()[i];
          if (!(z > 0.0f)) z = std::numeric_limits<float>::quiet_NaN();
          std::memcpy(pixels.data() + 4 * i, &z, 4);
        }
      }
      depth.data = pixels;
      if (Status s = writer.write(depth_c, stamp_ns, detail::encodeRosImage(depth)); !s) return s;

      detail::RosImage color;
      color.header = header;
      color.height = static_cast<std::uint32_t>(frame->color.height());
      color.width = static_cast<std::uint32_t>(frame->color.width());
      color.encoding = "rgb8";
      color.step = color.width * 3;
      color.data = std::span(reinterpret_cast<const std::uint8_t*>(frame->color.data()),
                             frame->color.size() * 3);
      if (Status s = writer.write(color_c, stamp_ns, detail::encodeRosImage(color)); !s) return s;

      const PinholeIntrinsics& K = frame->intrinsics;
      detail::RosCameraInfo info;
      info.header = header;
      info.width = static_cast<std::uint32_t>(w);
      info.height = static_cast<std::uint32_t>(h);
      info.distortion_model = "plumb_bob";
      info.D = {0.0, 0.0, 0.0, 0.0, 0.0};  // frames are undistorted
      info.K = {K.fx_px, 0.0, K.cx_px, 0.0, K.fy_px, K.cy_px, 0.0, 0.0, 1.0};
      info.R = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
      info.P = {K.fx_px, 0.0, K.cx_px, 0.0, 0.0, K.fy_px, K.cy_px, 0.0, 0.0, 0.0, 1.0, 0.0};
      if (Status s = writer.write(info_c, stamp_ns, detail::encodeRosCameraInfo(info)); !s) {
        return s;
      }
      if (options.progress) options.progress(position + 1 - options.first, last - options.first);
    }
    return writer.close();
  });
}

}  // namespace sonomap::io
