// ROS bags: frames written by writeBag read back unchanged (every compression and depth
// encoding); a bag in the layout of TUM RGB-D's (tf/tfMessage, '/'-prefixed frames, a TF chain
// with a static edge, bgr8 color, 16UC1 depth) gives the chained, interpolated pose; damaged
// bags and wrong topics are clear errors naming the file.

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include <gtest/gtest.h>

#include "../../../src/io/ros_messages.hpp"
#include "../../../src/io/rosbag_format.hpp"
#include "sonomap/io/frame_source.hpp"
#include "sonomap/io/rosbag.hpp"

namespace sonomap::io {
namespace {

namespace fs = std::filesystem;

#define EXPECT_MENTIONS(message, text) \
  EXPECT_NE((message).find(text), std::string::npos) << "message: " << (message)

fs::path tempPath(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("sonomap_rosbag_" + std::to_string(::getpid()) + "_" +
                                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::create_directories(dir);
  return dir / name;
}

Transform poseOf(const Eigen::Vector3d& t, double yaw_rad) {
  Transform T = Transform::Identity();
  T.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = t;
  return T;
}

/// Four 16x12 frames with known depth (whole millimetres, some invalid), color, pose and K.
class FramesSource final : public FrameSource {
 public:
  FramesSource() {
    for (int k = 0; k < 4; ++k) {
      Frame f;
      f.index = static_cast<std::size_t>(k);
      f.timestamp_s = 1305031102.175304 + 0.0333 * k;
      f.intrinsics = {16, 12, 20.5, 21.25, 7.5, 5.75};
      f.T_W_S = poseOf({0.1 * k, -0.2, 1.5}, 0.3 * k);
      f.depth_m = Image<float>(16, 12);
      f.color = Image<Rgb8>(16, 12);
      for (int y = 0; y < 12; ++y) {
        for (int x = 0; x < 16; ++x) {
          f.depth_m(x, y) =
              (x + y) % 5 == 0 ? 0.0f : static_cast<float>(500 + 37 * x + 11 * y + k) * 0.001f;
          f.color(x, y) = {static_cast<std::uint8_t>(10 * x), static_cast<std::uint8_t>(20 * y),
                           static_cast<std::uint8_t>(k)};
        }
      }
      f.source = "frame " + std::to_string(k);
      frames_.push_back(std::move(f));
    }
  }
  [[nodiscard]] std::size_t size() const override { return frames_.size(); }
  [[nodiscard]] Expected<Frame> read(std::size_t position) const override {
    return frames_.at(position);
  }
  [[nodiscard]] std::string description() const override { return "test frames"; }

 private:
  std::vector<Frame> frames_;
};

class RosbagRoundTrip
    : public ::testing::TestWithParam<std::tuple<BagCompression, BagDepthEncoding>> {};

TEST_P(RosbagRoundTrip, FramesReadBackUnchanged) {
  const auto [compression, encoding] = GetParam();
  const FramesSource frames;
  const fs::path bag = tempPath("frames.bag");
  BagWriteOptions options;
  options.compression = compression;
  options.depth_encoding = encoding;
  ASSERT_TRUE(writeBag(frames, bag, options));
  auto source = BagSource::open(bag);
  ASSERT_TRUE(source) << source.error().message;
  ASSERT_EQ((*source)->size(), frames.size());
  EXPECT_EQ((*source)->frameChain(), (std::vector<std::string>{"world", "camera"}));
  EXPECT_EQ((*source)->stats().transforms, 4u);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const Frame expected = *frames.read(i);
    auto frame = (*source)->read(i);
    ASSERT_TRUE(frame) << frame.error().message;
    EXPECT_EQ(frame->index, i);
    EXPECT_NEAR(frame->timestamp_s, expected.timestamp_s, 1e-6);
    EXPECT_EQ(frame->intrinsics.width_px, 16);
    EXPECT_EQ(frame->intrinsics.fx_px, 20.5);
    EXPECT_EQ(frame->intrinsics.fy_px, 21.25);
    EXPECT_EQ(frame->intrinsics.cx_px, 7.5);
    EXPECT_EQ(frame->intrinsics.cy_px, 5.75);
    EXPECT_TRUE(frame->T_W_S.isApprox(expected.T_W_S, 1e-12));
    for (int y = 0; y < 12; ++y) {
      for (int x = 0; x < 16; ++x) {
        if (encoding == BagDepthEncoding::k32FC1) {
          ASSERT_EQ(frame->depth_m(x, y), expected.depth_m(x, y)) << x << "," << y;
        } else {
          ASSERT_NEAR(frame->depth_m(x, y), expected.depth_m(x, y), 1e-6) << x << "," << y;
        }
        ASSERT_EQ(frame->color(x, y), expected.color(x, y));
      }
    }
  }
  // Part of the frames, through openDataset.
  options.first = 1;
  options.last = 3;
  ASSERT_TRUE(writeBag(frames, bag, options));
  auto part = openDataset(bag);
  ASSERT_TRUE(part) << part.error().message;
  EXPECT_EQ((*part)->size(), 2u);
  EXPECT_EQ((*part)->description().rfind("ROS bag ", 0), 0u) << (*part)->description();
  EXPECT_TRUE((*part)->read(0)->T_W_S.isApprox(frames.read(1)->T_W_S, 1e-12));
  fs::remove_all(bag.parent_path());
}

INSTANTIATE_TEST_SUITE_P(
    AllCompressions, RosbagRoundTrip,
    ::testing::Combine(::testing::Values(BagCompression::kNone, BagCompression::kBz2,
                                         BagCompression::kLz4),
                       ::testing::Values(BagDepthEncoding::k32FC1, BagDepthEncoding::k16UC1)));

// Full-size frames: chunks of megabytes that compress well, so the reader grows its buffer as
// the chunk decompresses (it never trusts the stated size for the allocation up front).
TEST(RosbagRoundTripLarge, SyntheticOfficeFramesReadBackUnchanged) {
  auto office = openDataset("synthetic:office:2");
  ASSERT_TRUE(office) << office.error().message;
  for (BagCompression compression : {BagCompression::kBz2, BagCompression::kLz4}) {
    const fs::path bag = tempPath("office.bag");
    BagWriteOptions options;
    options.compression = compression;
    ASSERT_TRUE(writeBag(**office, bag, options));
    auto source = BagSource::open(bag);
    ASSERT_TRUE(source) << source.error().message;
    ASSERT_EQ((*source)->size(), 2u);
    for (std::size_t i = 0; i < 2; ++i) {
      const Frame expected = *(*office)->read(i);
      const Frame frame = *(*source)->read(i);
      ASSERT_EQ(frame.depth_m.width(), 640);
      EXPECT_EQ(std::memcmp(frame.depth_m.data(), expected.depth_m.data(),
                            expected.depth_m.size() * sizeof(float)),
                0);
      EXPECT_EQ(std::memcmp(frame.color.data(), expected.color.data(), expected.color.size() * 3),
                0);
      EXPECT_TRUE(frame.T_W_S.isApprox(expected.T_W_S, 1e-12));
    }
    fs::remove_all(bag.parent_path());
  }
}

/// A bag laid out like TUM RGB-D's, written message by message.
struct TumLikeBag {
  BagCompression compression = BagCompression::kLz4;
  std::string depth_encoding = "16UC1";
  const detail::RosMessageType* depth_type = &detail::kRosImage;
  std::string depth_md5 = std::string(detail::kRosImage.md5sum);

  void write(const fs::path& path) const {
    std::ofstream out(path, std::ios::binary);
    detail::BagWriter writer(out, compression, 4096);
    const auto c_tf = writer.addConnection("/tf", "tf/tfMessage",
                                           std::string(detail::kRosTfMessageOld.md5sum), "");
    const auto c_static = writer.addConnection("/tf_static", "tf2_msgs/TFMessage",
                                               std::string(detail::kRosTfMessage.md5sum), "");
    const auto c_depth =
        writer.addConnection("/camera/depth/image", std::string(depth_type->name), depth_md5, "");
    const auto c_rgb = writer.addConnection("/camera/rgb/image_color", "sensor_msgs/Image",
                                            std::string(detail::kRosImage.md5sum), "");
    const auto c_info = writer.addConnection("/camera/rgb/camera_info", "sensor_msgs/CameraInfo",
                                             std::string(detail::kRosCameraInfo.md5sum), "");
    const auto ns = [](double s) { return static_cast<std::uint64_t>(std::llround(s * 1e9)); };
    const auto transform = [&](double t, const char* parent, const char* child,
                               const Transform& T) {
      detail::RosTransform tf;
      tf.header = {0, ns(t), parent};
      tf.child_frame_id = child;
      tf.translation = T.translation();
      tf.rotation = Eigen::Quaterniond(T.rotation());
      return tf;
    };
    // world -> kinect moves from yaw 0 at x = 0 to yaw 90 deg at x = 1 between 1.0 and 1.1 s;
    // kinect -> rgb optical frame is static, 0.5 m up.
    ASSERT_TRUE(writer.write(
        c_static, ns(0.5),
        detail::encodeRosTfMessage(
            {transform(0.5, "/kinect", "/openni_rgb_optical_frame", poseOf({0, 0, 0.5}, 0))})));
    for (const auto& [t, x, yaw] :
         {std::tuple{1.0, 0.0, 0.0}, std::tuple{1.1, 1.0, 0.5 * std::numbers::pi}}) {
      ASSERT_TRUE(writer.write(
          c_tf, ns(t),
          detail::encodeRosTfMessage({transform(t, "/world", "/kinect", poseOf({x, 0, 0}, yaw))})));
    }
    detail::RosCameraInfo info;
    info.header = {0, ns(1.0), "/openni_rgb_optical_frame"};
    info.width = 4;
    info.height = 3;
    info.K = {3, 0, 1.5, 0, 3, 1, 0, 0, 1};
    ASSERT_TRUE(writer.write(c_info, ns(1.0), detail::encodeRosCameraInfo(info)));
    // Depth at 1.05 (posed, color at 1.06), 1.09 (no color within 0.02 s), 1.2 (no TF).
    std::vector<std::uint8_t> rgb(4 * 3 * 3);
    for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<std::uint8_t>(i);
    detail::RosImage color;
    color.header = {0, ns(1.06), "/openni_rgb_optical_frame"};
    color.width = 4;
    color.height = 3;
    color.encoding = "bgr8";
    color.step = 12;
    color.data = rgb;
    ASSERT_TRUE(writer.write(c_rgb, ns(1.06), detail::encodeRosImage(color)));
    color.header.stamp_ns = ns(1.2);
    ASSERT_TRUE(writer.write(c_rgb, ns(1.2), detail::encodeRosImage(color)));
    std::vector<std::uint8_t> mm(4 * 3 * 2, 0);
    const std::uint16_t raw = 1234;
    std::memcpy(mm.data() + 2, &raw, 2);  // pixel (1, 0)
    for (double t : {1.05, 1.09, 1.2}) {
      detail::RosImage depth;
      depth.header = {0, ns(t), "/openni_rgb_optical_frame"};
      depth.width = 4;
      depth.height = 3;
      depth.encoding = depth_encoding;
      depth.step = 8;
      depth.data = mm;
      ASSERT_TRUE(writer.write(c_depth, ns(t), detail::encodeRosImage(depth)));
    }
    ASSERT_TRUE(writer.close());
  }
};

TEST(RosbagTumLayout, ChainsAndInterpolatesTfAndConvertsImages) {
  for (BagCompression compression :
       {BagCompression::kNone, BagCompression::kBz2, BagCompression::kLz4}) {
    const fs::path bag = tempPath("tum.bag");
    TumLikeBag layout;
    layout.compression = compression;
    layout.write(bag);
    auto source = BagSource::open(bag);
    ASSERT_TRUE(source) << source.error().message;
    EXPECT_EQ((*source)->frameChain(),
              (std::vector<std::string>{"world", "kinect", "openni_rgb_optical_frame"}));
    const BagStats& stats = (*source)->stats();
    EXPECT_EQ(stats.depth_images, 3u);
    EXPECT_EQ(stats.frames, 1u);
    EXPECT_EQ(stats.skipped_no_color, 1u);
    EXPECT_EQ(stats.skipped_no_pose, 1u);
    auto frame = (*source)->read(0);
    ASSERT_TRUE(frame) << frame.error().message;
    // Halfway: x = 0.5, yaw 45 deg, then the static 0.5 m up.
    const Transform expected =
        poseOf({0.5, 0, 0}, 0.25 * std::numbers::pi) * poseOf({0, 0, 0.5}, 0);
    EXPECT_TRUE(frame->T_W_S.isApprox(expected, 1e-12)) << frame->T_W_S.matrix();
    EXPECT_NEAR(frame->timestamp_s, 1.05, 1e-9);
    EXPECT_FLOAT_EQ(frame->depth_m(1, 0), 1.234f);
    EXPECT_EQ(frame->depth_m(0, 0), 0.0f);
    EXPECT_EQ(frame->color(0, 0), (Rgb8{2, 1, 0}));  // bgr8 -> rgb
    EXPECT_EQ(frame->intrinsics.fx_px, 3.0);
    fs::remove_all(bag.parent_path());
  }
}

TEST(RosbagErrors, WrongTopicsFramesAndEncodingsAreNamed) {
  const fs::path bag = tempPath("tum.bag");
  TumLikeBag layout;
  layout.write(bag);
  BagOptions options;
  options.depth_topic = "/camera/depth_registered/image_raw";
  auto missing = BagSource::open(bag, options);
  ASSERT_FALSE(missing);
  EXPECT_MENTIONS(missing.error().message, bag.string());
  EXPECT_MENTIONS(missing.error().message, "no depth image messages on /camera/depth_registered");
  EXPECT_MENTIONS(missing.error().message, "3 x /camera/depth/image (sensor_msgs/Image)");
  EXPECT_MENTIONS(missing.error().message, "--bag-depth-topic");

  options = {};
  options.depth_topic = "/camera/rgb/camera_info";
  options.camera_info_topic = "/camera/rgb/image_color";
  auto wrong_type = BagSource::open(bag, options);
  ASSERT_FALSE(wrong_type);
  EXPECT_MENTIONS(wrong_type.error().message, "holds sensor_msgs/CameraInfo messages");

  options = {};
  options.world_frame = "map";
  auto no_world = BagSource::open(bag, options);
  ASSERT_FALSE(no_world);
  EXPECT_MENTIONS(no_world.error().message,
                  "no TF path from the sensor frame openni_rgb_optical_frame up to the world "
                  "frame map (it ends at world)");
  options = {};
  options.sensor_frame = "/openni_depth_optical_frame";
  auto no_sensor = BagSource::open(bag, options);
  ASSERT_FALSE(no_sensor);
  EXPECT_MENTIONS(no_sensor.error().message, "world -> kinect");

  layout.depth_md5 = "0123456789abcdef0123456789abcdef";
  layout.write(bag);
  auto md5 = BagSource::open(bag);
  ASSERT_FALSE(md5);
  EXPECT_MENTIONS(md5.error().message, "md5 0123456789abcdef0123456789abcdef");

  layout = {};
  layout.depth_encoding = "mono8";
  layout.write(bag);
  auto source = BagSource::open(bag);
  ASSERT_TRUE(source) << source.error().message;
  auto frame = (*source)->read(0);
  ASSERT_FALSE(frame);
  EXPECT_MENTIONS(frame.error().message, "/camera/depth/image message 0");
  EXPECT_MENTIONS(frame.error().message, "depth encoding 'mono8'");
  fs::remove_all(bag.parent_path());
}

std::string readBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void writeBytes(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

TEST(RosbagErrors, DamagedBagsAreRefusedWithTheFileName) {
  const fs::path bag = tempPath("cut.bag");
  TumLikeBag layout;
  layout.write(bag);
  const std::string bytes = readBytes(bag);

  writeBytes(bag, "not a bag at all\n");
  auto not_bag = openDataset(bag);
  ASSERT_FALSE(not_bag);
  EXPECT_MENTIONS(not_bag.error().message, "not a ROS bag");
  writeBytes(bag, "#ROSBAG V1.2\n" + bytes.substr(13));
  auto old = BagSource::open(bag);
  ASSERT_FALSE(old);
  EXPECT_MENTIONS(old.error().message, "ROS bag format 1.2");

  // Cut anywhere after the magic: an error naming the file, never a crash or a partial read
  // taken for the whole.
  std::size_t refused = 0;
  for (std::size_t cut = 13; cut < bytes.size(); cut += 7) {
    writeBytes(bag, bytes.substr(0, cut));
    auto source = BagSource::open(bag);
    if (!source) {
      ++refused;
      EXPECT_MENTIONS(source.error().message, bag.string());
    } else {
      // Only a cut inside the index after the last chunk leaves every frame readable.
      EXPECT_EQ((*source)->size(), 1u);
      EXPECT_TRUE((*source)->read(0));
    }
  }
  EXPECT_GT(refused, 0u);

  // A flipped byte inside the lz4 data of a chunk.
  std::string damaged = bytes;
  const std::size_t chunk = damaged.find("compression=lz4");
  ASSERT_NE(chunk, std::string::npos);
  for (std::size_t i = chunk + 200; i < chunk + 260; ++i)
    damaged[i] = static_cast<char>(~damaged[i]);
  writeBytes(bag, damaged);
  auto corrupt = BagSource::open(bag);
  ASSERT_FALSE(corrupt);
  EXPECT_MENTIONS(corrupt.error().message, bag.string());
  fs::remove_all(bag.parent_path());
}

TEST(RosbagWrite, RefusesFramesItCannotWriteAndKeepsTheOldBag) {
  const fs::path bag = tempPath("keep.bag");
  writeBytes(bag, "old");
  class CloudOnly final : public FrameSource {
   public:
    [[nodiscard]] std::size_t size() const override { return 1; }
    [[nodiscard]] Expected<Frame> read(std::size_t) const override {
      Frame f;
      f.source = "cloud.ply";
      return f;
    }
    [[nodiscard]] std::string description() const override { return "cloud"; }
  } cloud;
  const Status status = writeBag(cloud, bag);
  ASSERT_FALSE(status);
  EXPECT_MENTIONS(status.error().message, "cloud.ply: frame 0 has no depth or color image");
  EXPECT_EQ(readBytes(bag), "old");
  fs::remove_all(bag.parent_path());
}

}  // namespace
}  // namespace sonomap::io
