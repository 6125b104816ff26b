#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>
#include <unordered_map>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sonomap/io/frame_source.hpp"
#include "sonomap/io/rgbd_to_cloud.hpp"
#include "sonomap/io/seven_scenes.hpp"
#include "support/shared_data.hpp"

namespace sonomap::io {
namespace {

namespace fs = std::filesystem;

constexpr const char* kRedKitchen = "data/7scenes-redkitchen";

/// Median distance from each point of `query` (every `step`-th) to its nearest point in `reference`
/// (voxel hash with 5 cm cells; distances above 5 cm are reported as found or clipped there).
double medianNearestDistance(const PointCloud& reference, const PointCloud& query,
                             std::size_t step) {
  constexpr double cell = 0.05;
  const auto key = [](const Eigen::Vector3f& p, int dx, int dy, int dz) {
    const auto c = [](float v) { return static_cast<std::int64_t>(std::floor(v / cell)); };
    return ((c(p.x()) + dx) * 73856093) ^ ((c(p.y()) + dy) * 19349663) ^
           ((c(p.z()) + dz) * 83492791);
  };
  std::unordered_multimap<std::int64_t, std::size_t> grid;
  for (std::size_t i = 0; i < reference.size(); ++i)
    grid.emplace(key(reference.points[i], 0, 0, 0), i);
  std::vector<double> distances;
  for (std::size_t i = 0; i < query.size(); i += step) {
    const Eigen::Vector3f& q = query.points[i];
    double best = cell;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto range = grid.equal_range(key(q, dx, dy, dz));
          for (auto it = range.first; it != range.second; ++it) {
            best = std::min(best, static_cast<double>((reference.points[it->second] - q).norm()));
          }
        }
    distances.push_back(best);
  }
  std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
  return distances[distances.size() / 2];
}

TEST(SevenScenes, RealFrameZeroLoads) {
  SONOMAP_REQUIRE_SHARED(folder, kRedKitchen);
  auto source = SevenScenesSource::open(folder);
  ASSERT_TRUE(source.ok()) << source.error().message;
  EXPECT_EQ((*source)->size(), 300u);
  EXPECT_EQ((*source)->frameNumbers().front(), 0u);
  EXPECT_EQ((*source)->frameNumbers().back(), 299u);
  auto frame = (*source)->read(0);
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  EXPECT_EQ(frame->index, 0u);
  EXPECT_DOUBLE_EQ(frame->timestamp_s, 0.0);
  EXPECT_EQ(frame->depth_m.width(), 640);
  EXPECT_EQ(frame->depth_m.height(), 480);
  EXPECT_EQ(frame->color.width(), 640);
  EXPECT_EQ(frame->color.height(), 480);
  EXPECT_TRUE(frame->categories.empty());
  EXPECT_DOUBLE_EQ(frame->intrinsics.fx_px, 585.0);
  EXPECT_DOUBLE_EQ(frame->intrinsics.fy_px, 585.0);
  EXPECT_DOUBLE_EQ(frame->intrinsics.cx_px, 320.0);
  EXPECT_DOUBLE_EQ(frame->intrinsics.cy_px, 240.0);
  // Equals frame-000000.pose.txt: translation exactly, rotation up to the snap to the nearest
  // rotation (the file's 7-digit rotation is orthonormal to ~1e-4).
  Eigen::Matrix4d file_pose;
  std::ifstream pose_file(folder / "frame-000000.pose.txt");
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) pose_file >> file_pose(r, c);
  ASSERT_TRUE(pose_file);
  const Eigen::Matrix4d T = frame->T_W_S.matrix();
  EXPECT_LT((T.topLeftCorner<3, 3>() - file_pose.topLeftCorner<3, 3>()).cwiseAbs().maxCoeff(),
            1e-4);
  EXPECT_EQ(Eigen::Vector3d(T.topRightCorner<3, 1>()),
            Eigen::Vector3d(file_pose.topRightCorner<3, 1>()));
  EXPECT_NEAR(T(0, 3), -0.34045634, 1e-12);
  EXPECT_EQ(T.row(3), Eigen::RowVector4d(0, 0, 0, 1));

  std::size_t valid = 0;
  float min_z = 1e9f, max_z = 0.0f;
  for (const float z : frame->depth_m.pixels()) {
    if (z > 0.0f) {
      ++valid;
      min_z = std::min(min_z, z);
      max_z = std::max(max_z, z);
    }
  }
  std::printf("frame 0: %zu valid depth pixels, depth %.3f..%.3f m\n", valid, min_z, max_z);
  // Measured: 273943 valid pixels (89 %), depth 0.801..3.493 m.
  EXPECT_GT(valid, 260000u);
  EXPECT_LT(valid, 290000u);
  EXPECT_NEAR(min_z, 0.801f, 0.002f);
  EXPECT_NEAR(max_z, 3.493f, 0.002f);

  auto via_detection = openDataset(folder);
  ASSERT_TRUE(via_detection.ok()) << via_detection.error().message;
  EXPECT_EQ((*via_detection)->size(), 300u);
  EXPECT_NE((*via_detection)->description().find("7-Scenes"), std::string::npos);
  EXPECT_NE((*via_detection)->description().find("300 frames"), std::string::npos);
}

TEST(SevenScenes, PosesAreCameraToWorldFramesZeroAndFortyOverlap) {
  SONOMAP_REQUIRE_SHARED(folder, kRedKitchen);
  auto source = SevenScenesSource::open(folder);
  ASSERT_TRUE(source.ok());
  auto f0 = (*source)->read(0);
  auto f40 = (*source)->read(40);
  ASSERT_TRUE(f0.ok() && f40.ok());
  CloudOptions options;
  options.stride_px = 4;
  auto c0 = depthToCloud(*f0, options);
  auto c40 = depthToCloud(*f40, options);
  ASSERT_TRUE(c0.ok() && c40.ok());
  const double median =
      medianNearestDistance(transformCloud(*c0, f0->T_W_S), transformCloud(*c40, f40->T_W_S), 7);
  const double inverted = medianNearestDistance(transformCloud(*c0, f0->T_W_S.inverse()),
                                                transformCloud(*c40, f40->T_W_S.inverse()), 7);
  std::printf("frames 0/40 median NN distance: %.2f cm as camera-to-world, %.2f cm inverted\n",
              100 * median, 100 * inverted);
  EXPECT_LT(median, 0.03);
  EXPECT_GT(inverted, 2 * median);
}

TEST(SevenScenes, ConcurrentReadsMatchSerialReads) {
  SONOMAP_REQUIRE_SHARED(folder, kRedKitchen);
  auto source = SevenScenesSource::open(folder);
  ASSERT_TRUE(source.ok());
  const std::vector<std::size_t> positions = {3, 77, 3, 150};
  std::vector<Frame> parallel(positions.size());
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < positions.size(); ++i) {
    threads.emplace_back([&, i] { parallel[i] = *(*source)->read(positions[i]); });
  }
  for (auto& thread : threads) thread.join();
  for (std::size_t i = 0; i < positions.size(); ++i) {
    auto serial = (*source)->read(positions[i]);
    ASSERT_TRUE(serial.ok());
    EXPECT_EQ(parallel[i].index, positions[i]);
    EXPECT_EQ(parallel[i].depth_m.pixels(), serial->depth_m.pixels());
    EXPECT_EQ(parallel[i].color.pixels(), serial->color.pixels());
    EXPECT_TRUE(parallel[i].T_W_S.isApprox(serial->T_W_S, 0.0));
  }
}

/// Mean distance (clipped at 10 px) from foreground depth-discontinuity pixels to the nearest
/// Canny edge of the frame's (registered) color image.
double edgeMisalignment_px(const Frame& frame) {
  const int w = frame.depth_m.width(), h = frame.depth_m.height();
  cv::Mat rgb(h, w, CV_8UC3, const_cast<Rgb8*>(frame.color.data()));
  cv::Mat gray, edges, distance;
  cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
  cv::Canny(gray, edges, 50, 150);
  cv::distanceTransform(255 - edges, distance, cv::DIST_L2, 3);
  double sum = 0.0;
  int count = 0;
  for (int v = 1; v + 1 < h; ++v) {
    for (int u = 1; u + 1 < w; ++u) {
      const float d = frame.depth_m(u, v);
      if (d <= 0.0f) continue;
      const float right = frame.depth_m(u + 1, v), below = frame.depth_m(u, v + 1);
      const bool edge = (right > 0.0f && right > 1.1f * d) || (below > 0.0f && below > 1.1f * d);
      if (!edge) continue;
      sum += std::min(distance.at<float>(v, u), 10.0f);
      ++count;
    }
  }
  return sum / count;
}

TEST(SevenScenes, ReprojectionRegistersColorBetterThanSameIndex) {
  SONOMAP_REQUIRE_SHARED(folder, kRedKitchen);
  SevenScenesOptions same;
  same.registration = ColorRegistration::kSameIndex;
  auto same_source = SevenScenesSource::open(folder, same);
  auto reprojected_source = SevenScenesSource::open(folder);
  ASSERT_TRUE(same_source.ok() && reprojected_source.ok());
  double same_px = 0.0, reprojected_px = 0.0;
  for (std::size_t position : {30u, 150u, 270u}) {
    auto a = (*same_source)->read(position);
    auto b = (*reprojected_source)->read(position);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(a->depth_m.pixels(), b->depth_m.pixels());
    same_px += edgeMisalignment_px(*a) / 3;
    reprojected_px += edgeMisalignment_px(*b) / 3;
  }
  std::printf("depth-edge to color-edge distance: same-index %.2f px, reprojected %.2f px\n",
              same_px, reprojected_px);
  EXPECT_LT(reprojected_px, same_px - 0.5);
}

/// A temporary folder with copies of real frames, renamed to the given numbers.
class CorruptSevenScenes : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto shared = test::sharedPath(kRedKitchen);
    if (!shared) {
      if (test::inCi()) FAIL() << "../shared/" << kRedKitchen << " is missing";
      GTEST_SKIP() << "../shared/" << kRedKitchen << " not found";
    }
    real_ = *shared;
    dir_ = fs::temp_directory_path() /
           ("sonomap_7scenes_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    fs::copy_file(real_ / "camera-intrinsics.txt", dir_ / "camera-intrinsics.txt");
    copyFrame(0, 0);
    copyFrame(1, 5);
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  void copyFrame(int from, int to) {
    for (const char* suffix : {".color.jpg", ".depth.png", ".pose.txt"}) {
      fs::copy_file(real_ / name(from, suffix), dir_ / name(to, suffix),
                    fs::copy_options::overwrite_existing);
    }
  }
  static std::string name(int number, const char* suffix) {
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, "frame-%06d%s", number, suffix);
    return buffer;
  }
  void write(const std::string& file, const std::string& text) {
    std::ofstream(dir_ / file, std::ios::binary) << text;
  }
  void truncateTo(const std::string& file, double fraction) {
    fs::resize_file(dir_ / file,
                    static_cast<std::uintmax_t>(fs::file_size(dir_ / file) * fraction));
  }
  void garble(const std::string& file, std::uintmax_t offset, std::size_t count) {
    std::fstream f(dir_ / file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(offset));
    for (std::size_t i = 0; i < count; ++i) f.put(static_cast<char>(0xA5 ^ (i * 37)));
  }
  /// The error of reading frame position 0 (frame-000000).
  std::string readError() {
    auto source = SevenScenesSource::open(dir_);
    if (!source) return source.error().message;
    auto frame = (*source)->read(0);
    return frame ? std::string() : frame.error().message;
  }
  fs::path real_, dir_;
};

#define EXPECT_ERROR_MENTIONS(message, a, b)                     \
  do {                                                           \
    const std::string m = (message);                             \
    EXPECT_NE(m.find(a), std::string::npos) << "message: " << m; \
    EXPECT_NE(m.find(b), std::string::npos) << "message: " << m; \
  } while (0)

TEST_F(CorruptSevenScenes, GapsAreAllowedAndNumbersKept) {
  auto source = SevenScenesSource::open(dir_);
  ASSERT_TRUE(source.ok()) << source.error().message;
  ASSERT_EQ((*source)->size(), 2u);
  auto frame = (*source)->read(1);
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  EXPECT_EQ(frame->index, 5u);
  EXPECT_NEAR(frame->timestamp_s, 5.0 / 30.0, 1e-12);
  EXPECT_FALSE((*source)->read(2).ok());
}

TEST_F(CorruptSevenScenes, TruncatedDepthPng) {
  truncateTo("frame-000000.depth.png", 0.5);
  EXPECT_ERROR_MENTIONS(readError(), "frame-000000.depth.png", "depth PNG");
}

TEST_F(CorruptSevenScenes, GarbledDepthPng) {
  garble("frame-000000.depth.png", 2000, 64);
  EXPECT_ERROR_MENTIONS(readError(), "frame-000000.depth.png", "corrupt");
}

TEST_F(CorruptSevenScenes, EightBitDepthPng) {
  cv::imwrite((dir_ / "frame-000000.depth.png").string(),
              cv::Mat(480, 640, CV_8UC1, cv::Scalar(10)));
  EXPECT_ERROR_MENTIONS(readError(), "frame-000000.depth.png", "16-bit");
}

TEST_F(CorruptSevenScenes, DepthThatIsNotAPng) {
  write("frame-000000.depth.png", "hello");
  EXPECT_ERROR_MENTIONS(readError(), "frame-000000.depth.png", "not a PNG");
}

TEST_F(CorruptSevenScenes, TruncatedColorJpeg) {
  truncateTo("frame-000000.color.jpg", 0.6);
  EXPECT_ERROR_MENTIONS(readError(), "frame-000000.color.jpg", "truncated JPEG");
}

TEST_F(CorruptSevenScenes, JpegWithTrailingBytesStillReads) {
  std::ofstream(dir_ / "frame-000000.color.jpg", std::ios::binary | std::ios::app)
      << std::string(100, 'x');
  EXPECT_EQ(readError(), "");
}

TEST_F(CorruptSevenScenes, GarbledColorJpegHeader) {
  garble("frame-000000.color.jpg", 0, 16);
  EXPECT_ERROR_MENTIONS(readError(), "frame-000000.color.jpg", "cannot decode");
}

TEST_F(CorruptSevenScenes, EmptyColorFile) {
  write("frame-000000.color.jpg", "");
  EXPECT_ERROR_MENTIONS(readError(), "frame-000000.color.jpg", "empty");
}

TEST_F(CorruptSevenScenes, ColorSizeMismatch) {
  cv::imwrite((dir_ / "frame-000000.color.jpg").string(),
              cv::Mat(240, 320, CV_8UC3, cv::Scalar(1, 2, 3)));
  EXPECT_ERROR_MENTIONS(readError(), "frame-000000.color.jpg", "320x240");
}

TEST_F(CorruptSevenScenes, PoseWithTooFewNumbers) {
  write("frame-000000.pose.txt", "1 0 0 0\n0 1 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_ERROR_MENTIONS(readError(), "frame-000000.pose.txt",
                        "line 2: expected 4 numbers, found 3");
}

TEST_F(CorruptSevenScenes, PoseWithText) {
  write("frame-000000.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1 abc\n0 0 0 1\n");
  EXPECT_ERROR_MENTIONS(readError(), "frame-000000.pose.txt",
                        "line 3: 'abc' is not a finite number");
}

TEST_F(CorruptSevenScenes, PoseWithNan) {
  write("frame-000000.pose.txt", "1 0 0 nan\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_ERROR_MENTIONS(readError(), "frame-000000.pose.txt", "line 1");
}

TEST_F(CorruptSevenScenes, TruncatedPose) {
  truncateTo("frame-000000.pose.txt", 0.4);
  EXPECT_ERROR_MENTIONS(readError(), "frame-000000.pose.txt", "line");
}

TEST_F(CorruptSevenScenes, NonRigidPose) {
  write("frame-000000.pose.txt", "2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  EXPECT_ERROR_MENTIONS(readError(), "frame-000000.pose.txt", "not a rigid transform");
}

TEST_F(CorruptSevenScenes, MissingPoseFile) {
  fs::remove(dir_ / "frame-000005.pose.txt");
  EXPECT_ERROR_MENTIONS(readError(), "frame-000005.pose.txt", "not found");
}

TEST_F(CorruptSevenScenes, MissingColorFile) {
  fs::remove(dir_ / "frame-000000.color.jpg");
  EXPECT_ERROR_MENTIONS(readError(), "frame-000000.color.jpg", "not found");
}

TEST_F(CorruptSevenScenes, MissingOrBadIntrinsics) {
  fs::remove(dir_ / "camera-intrinsics.txt");
  EXPECT_ERROR_MENTIONS(readError(), "camera-intrinsics.txt", "not found");
  write("camera-intrinsics.txt", "585 0 320\n0 585 240\n");
  EXPECT_ERROR_MENTIONS(readError(), "camera-intrinsics.txt", "truncated");
  write("camera-intrinsics.txt", "585 1 320\n0 585 240\n0 0 1\n");
  EXPECT_ERROR_MENTIONS(readError(), "camera-intrinsics.txt", "pinhole");
  write("camera-intrinsics.txt", "-585 0 320\n0 585 240\n0 0 1\n");
  EXPECT_ERROR_MENTIONS(readError(), "camera-intrinsics.txt", "positive");
  // A K that cannot belong to the 640x480 images: principal point outside them.
  write("camera-intrinsics.txt", "585 0 700\n0 585 240\n0 0 1\n");
  EXPECT_ERROR_MENTIONS(readError(), "camera-intrinsics.txt: principal point (700, 240)",
                        "640x480 image " + (dir_ / "frame-000000.depth.png").string());
}

TEST_F(CorruptSevenScenes, BadOptions) {
  SevenScenesOptions options;
  options.color_fx_px = -1.0;
  EXPECT_FALSE(SevenScenesSource::open(dir_, options).ok());
  options = {};
  options.color_offset_x_m = std::nan("");
  EXPECT_FALSE(SevenScenesSource::open(dir_, options).ok());
  options = {};
  options.depth_scale_m = 0.0;
  EXPECT_FALSE(SevenScenesSource::open(dir_, options).ok());
}

TEST_F(CorruptSevenScenes, DetectionErrors) {
  auto missing = openDataset(dir_ / "nope");
  ASSERT_FALSE(missing.ok());
  EXPECT_ERROR_MENTIONS(missing.error().message, "nope", "does not exist");
  fs::create_directories(dir_ / "empty");
  auto empty = openDataset(dir_ / "empty");
  ASSERT_FALSE(empty.ok());
  EXPECT_ERROR_MENTIONS(empty.error().message, "empty", "unrecognized dataset layout");
  auto file = openDataset(dir_ / "camera-intrinsics.txt");
  ASSERT_FALSE(file.ok());
  EXPECT_ERROR_MENTIONS(file.error().message, "camera-intrinsics.txt", "not a directory");
  fs::create_directories(dir_ / "scene" / "seq-01");
  fs::copy_file(dir_ / "frame-000000.depth.png",
                dir_ / "scene" / "seq-01" / "frame-000000.depth.png");
  auto parent = openDataset(dir_ / "scene");
  ASSERT_FALSE(parent.ok());
  EXPECT_ERROR_MENTIONS(parent.error().message, "seq-01", "open one of them");
  auto ok = openDataset(dir_);
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  EXPECT_EQ((*ok)->size(), 2u);
}

}  // namespace
}  // namespace sonomap::io
