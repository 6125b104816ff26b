#include "ros_messages.hpp"

#include <bit>
#include <cstring>

#include <fmt/format.h>

namespace sonomap::io::detail {

// Definitions as `gendeps --cat` writes them, without comments (the md5 ignores comments).
const RosMessageType kRosImage{"sensor_msgs/Image", "060021388200f6f0f447d0fcd9c64743",
                               R"(Header header
uint32 height
uint32 width
string encoding
uint8 is_bigendian
uint32 step
uint8[] data
================================================================================
MSG: std_msgs/Header
uint32 seq
time stamp
string frame_id
)"};

const RosMessageType kRosCameraInfo{"sensor_msgs/CameraInfo", "c9a58c1b0b154e0e6da7578cb991d214",
                                    R"(Header header
uint32 height
uint32 width
string distortion_model
float64[] D
float64[9]  K
float64[9]  R
float64[12] P
uint32 binning_x
uint32 binning_y
RegionOfInterest roi
================================================================================
MSG: std_msgs/Header
uint32 seq
time stamp
string frame_id
================================================================================
MSG: sensor_msgs/RegionOfInterest
uint32 x_offset
uint32 y_offset
uint32 height
uint32 width
bool do_rectify
)"};

namespace {
constexpr std::string_view kTfDefinition = R"(geometry_msgs/TransformStamped[] transforms
================================================================================
MSG: geometry_msgs/TransformStamped
Header header
string child_frame_id
Transform transform
================================================================================
MSG: std_msgs/Header
uint32 seq
time stamp
string frame_id
================================================================================
MSG: geometry_msgs/Transform
Vector3 translation
Quaternion rotation
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
================================================================================
MSG: geometry_msgs/Quaternion
float64 x
float64 y
float64 z
float64 w
)";
}  // namespace

const RosMessageType kRosTfMessage{"tf2_msgs/TFMessage", "94810edda583a504dfda3829e70d7eec",
                                   kTfDefinition};
const RosMessageType kRosTfMessageOld{"tf/tfMessage", "94810edda583a504dfda3829e70d7eec",
                                      kTfDefinition};

namespace {

static_assert(std::endian::native == std::endian::little, "ROS 1 serialization is little-endian");

class Reader {
 public:
  Reader(std::span<const std::uint8_t> bytes, const std::string& where)
      : bytes_(bytes), where_(where) {}

  [[nodiscard]] bool ok() const { return error_.empty(); }
  [[nodiscard]] Error error() const { return Error{error_}; }

  std::span<const std::uint8_t> take(std::size_t n, const char* what) {
    if (!ok()) return {};
    if (n > bytes_.size() - pos_) {
      error_ = fmt::format("{}: {} needs {} bytes but {} are left (truncated message?)", where_,
                           what, n, bytes_.size() - pos_);
      return {};
    }
    const auto out = bytes_.subspan(pos_, n);
    pos_ += n;
    return out;
  }
  template <typename T>
  T scalar(const char* what) {
    T v{};
    const auto b = take(sizeof(T), what);
    if (!b.empty()) std::memcpy(&v, b.data(), sizeof(T));
    return v;
  }
  std::string string(const char* what) {
    const auto n = scalar<std::uint32_t>(what);
    const auto b = take(n, what);
    return std::string(reinterpret_cast<const char*>(b.data()), b.size());
  }
  RosHeader header() {
    RosHeader h;
    h.seq = scalar<std::uint32_t>("header.seq");
    const auto sec = scalar<std::uint32_t>("header.stamp");
    const auto nsec = scalar<std::uint32_t>("header.stamp");
    if (ok() && nsec >= 1000000000u) {
      error_ = fmt::format("{}: header.stamp has {} ns (>= 1 s)", where_, nsec);
    }
    h.stamp_ns = std::uint64_t{sec} * 1000000000u + nsec;
    h.frame_id = string("header.frame_id");
    return h;
  }
  template <std::size_t N>
  void doubles(std::array<double, N>& out, const char* what) {
    for (double& v : out) v = scalar<double>(what);
  }
  /// Fails unless every byte was read: a longer message is another layout.
  void finish(const char* type) {
    if (ok() && pos_ != bytes_.size()) {
      error_ = fmt::format("{}: {} bytes left after the {} (not this message type?)", where_,
                           bytes_.size() - pos_, type);
    }
  }
  void fail(std::string message) {
    if (ok()) error_ = fmt::format("{}: {}", where_, message);
  }

 private:
  std::span<const std::uint8_t> bytes_;
  std::size_t pos_ = 0;
  std::string where_;
  std::string error_;
};

class Writer {
 public:
  template <typename T>
  void scalar(T v) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  void string(std::string_view s) {
    scalar(static_cast<std::uint32_t>(s.size()));
    bytes_.insert(bytes_.end(), s.begin(), s.end());
  }
  void header(const RosHeader& h) {
    scalar(h.seq);
    scalar(static_cast<std::uint32_t>(h.stamp_ns / 1000000000u));
    scalar(static_cast<std::uint32_t>(h.stamp_ns % 1000000000u));
    string(h.frame_id);
  }
  void raw(std::span<const std::uint8_t> b) { bytes_.insert(bytes_.end(), b.begin(), b.end()); }
  std::vector<std::uint8_t> take() { return std::move(bytes_); }

 private:
  std::vector<std::uint8_t> bytes_;
};

}  // namespace

Expected<RosHeader> decodeRosHeader(std::span<const std::uint8_t> bytes, const std::string& where) {
  Reader r(bytes, where);
  RosHeader h = r.header();
  if (!r.ok()) return r.error();
  return h;
}

Expected<RosImage> decodeRosImage(std::span<const std::uint8_t> bytes, const std::string& where) {
  Reader r(bytes, where);
  RosImage image;
  image.header = r.header();
  image.height = r.scalar<std::uint32_t>("height");
  image.width = r.scalar<std::uint32_t>("width");
  image.encoding = r.string("encoding");
  image.is_bigendian = r.scalar<std::uint8_t>("is_bigendian");
  image.step = r.scalar<std::uint32_t>("step");
  const auto size = r.scalar<std::uint32_t>("data");
  image.data = r.take(size, "data");
  r.finish("sensor_msgs/Image");
  if (r.ok() && std::uint64_t{image.step} * image.height != image.data.size()) {
    r.fail(fmt::format("image data has {} bytes, not step {} x height {}", image.data.size(),
                       image.step, image.height));
  }
  if (!r.ok()) return r.error();
  return image;
}

Expected<RosCameraInfo> decodeRosCameraInfo(std::span<const std::uint8_t> bytes,
                                            const std::string& where) {
  Reader r(bytes, where);
  RosCameraInfo info;
  info.header = r.header();
  info.height = r.scalar<std::uint32_t>("height");
  info.width = r.scalar<std::uint32_t>("width");
  info.distortion_model = r.string("distortion_model");
  const auto n = r.scalar<std::uint32_t>("D");
  if (n > 64) r.fail(fmt::format("D has {} coefficients (at most 64)", n));
  for (std::uint32_t i = 0; i < n && r.ok(); ++i) info.D.push_back(r.scalar<double>("D"));
  r.doubles(info.K, "K");
  r.doubles(info.R, "R");
  r.doubles(info.P, "P");
  r.take(2 * 4 + 4 * 4 + 1, "binning and roi");
  r.finish("sensor_msgs/CameraInfo");
  if (!r.ok()) return r.error();
  return info;
}

Expected<std::vector<RosTransform>> decodeRosTfMessage(std::span<const std::uint8_t> bytes,
                                                       const std::string& where) {
  Reader r(bytes, where);
  const auto n = r.scalar<std::uint32_t>("transforms");
  // Each transform takes at least 76 bytes, so a count beyond that is a corrupt length.
  if (r.ok() && std::uint64_t{n} * 76 > bytes.size()) {
    r.fail(fmt::format("{} transforms cannot fit in {} bytes", n, bytes.size()));
  }
  std::vector<RosTransform> transforms;
  for (std::uint32_t i = 0; i < n && r.ok(); ++i) {
    RosTransform t;
    t.header = r.header();
    t.child_frame_id = r.string("child_frame_id");
    for (int k = 0; k < 3; ++k) t.translation[k] = r.scalar<double>("translation");
    const double x = r.scalar<double>("rotation");
    const double y = r.scalar<double>("rotation");
    const double z = r.scalar<double>("rotation");
    const double w = r.scalar<double>("rotation");
    t.rotation = Eigen::Quaterniond(w, x, y, z);
    transforms.push_back(std::move(t));
  }
  r.finish("tf2_msgs/TFMessage");
  if (!r.ok()) return r.error();
  return transforms;
}

std::vector<std::uint8_t> encodeRosImage(const RosImage& image) {
  Writer w;
  w.header(image.header);
  w.scalar(image.height);
  w.scalar(image.width);
  w.string(image.encoding);
  w.scalar(image.is_bigendian);
  w.scalar(image.step);
  w.scalar(static_cast<std::uint32_t>(image.data.size()));
  w.raw(image.data);
  return w.take();
}

std::vector<std::uint8_t> encodeRosCameraInfo(const RosCameraInfo& info) {
  Writer w;
  w.header(info.header);
  w.scalar(info.height);
  w.scalar(info.width);
  w.string(info.distortion_model);
  w.scalar(static_cast<std::uint32_t>(info.D.size()));
  for (double d : info.D) w.scalar(d);
  for (double v : info.K) w.scalar(v);
  for (double v : info.R) w.scalar(v);
  for (double v : info.P) w.scalar(v);
  for (int i = 0; i < 6; ++i) w.scalar(std::uint32_t{0});  // binning x, y; roi x, y, h, w
  w.scalar(std::uint8_t{0});                               // roi.do_rectify
  return w.take();
}

std::vector<std::uint8_t> encodeRosTfMessage(const std::vector<RosTransform>& transforms) {
  Writer w;
  w.scalar(static_cast<std::uint32_t>(transforms.size()));
  for (const RosTransform& t : transforms) {
    w.header(t.header);
    w.string(t.child_frame_id);
    for (int k = 0; k < 3; ++k) w.scalar(t.translation[k]);
    w.scalar(t.rotation.x());
    w.scalar(t.rotation.y());
    w.scalar(t.rotation.z());
    w.scalar(t.rotation.w());
  }
  return w.take();
}

}  // namespace sonomap::io::detail
