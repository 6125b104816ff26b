// Bad dataset files (docs/reliability.md), without ../shared: poses, intrinsics, TUM lists,
// depth and color images. Exact messages: file, line or byte, problem.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "../../../src/io/file_reading.hpp"
#include "sonomap/core/transform.hpp"
#include "sonomap/io/frame_source.hpp"
#include "sonomap/io/rgbd_to_cloud.hpp"
#include "sonomap/io/seven_scenes.hpp"
#include "sonomap/io/tum_rgbd.hpp"

namespace sonomap::io {
namespace {

namespace fs = std::filesystem;

std::string matrixError(std::string_view text, int rows = 4, int cols = 4) {
  auto m = detail::parseMatrixText(text, "pose.txt", rows, cols);
  return m ? std::string("(accepted)") : m.error().message;
}

std::string poseError(std::string_view text) {
  auto m = detail::parseMatrixText(text, "pose.txt", 4, 4);
  if (!m) return m.error().message;
  auto T = rigidTransformFromMatrix(Eigen::Matrix4d(*m), "pose.txt");
  return T ? std::string("(accepted)") : T.error().message;
}

TEST(BadPose, TextProblems) {
  EXPECT_EQ(matrixError(""), "pose.txt: file is empty (expected a 4x4 matrix)");
  EXPECT_EQ(matrixError("\n\n  \n"),
            "pose.txt: line 3: file ends after 0 of 4 matrix rows (truncated?)");
  EXPECT_EQ(matrixError("1 0 0\n"), "pose.txt: line 1: expected 4 numbers, found 3");
  EXPECT_EQ(matrixError("1 0 0 0 0\n"), "pose.txt: line 1: expected 4 numbers, found 5");
  EXPECT_EQ(matrixError("1 0 zero 0\n"), "pose.txt: line 1: 'zero' is not a finite number");
  EXPECT_EQ(matrixError("1 0 0 0\n0 nan 0 0\n"), "pose.txt: line 2: 'nan' is not a finite number");
  EXPECT_EQ(matrixError("1 0 0 -inf\n"), "pose.txt: line 1: '-inf' is not a finite number");
  EXPECT_EQ(matrixError("1 0 0 1e400\n"), "pose.txt: line 1: '1e400' is not a finite number");
  EXPECT_EQ(matrixError("1 0 0 0\n0 1 0 0\n0 0 1 0\n"),
            "pose.txt: line 3: file ends after 3 of 4 matrix rows (truncated?)");
  EXPECT_EQ(matrixError("1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n0 0 0 1\n"),
            "pose.txt: line 5: unexpected extra content (a 4x4 matrix has 4 rows)");
  using namespace std::string_literals;
  EXPECT_EQ(matrixError("1 0 0 0\n0 1 0 0\n0 0 1\0 0\n0 0 0 1\n"s),
            "pose.txt: line 3: '1\0' is not a finite number"s);
  // Windows line ends, tabs and a leading '+' are fine.
  EXPECT_EQ(matrixError("+1\t0 0 0\r\n0 1 0 0\r\n0 0 1 0\r\n0 0 0 1\r\n"), "(accepted)");
}

TEST(BadPose, ByteOrderMarkIsNotData) {
  // Editors on Windows start text files with a UTF-8 BOM; it used to show up in the message as
  // an invisible prefix of the first number ("'\xEF\xBB\xBF1' is not a finite number").
  const std::string text = "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
  auto plain = detail::parseMatrixText(text, "pose.txt", 4, 4);
  auto bom = detail::parseMatrixText("\xEF\xBB\xBF" + text, "pose.txt", 4, 4);
  ASSERT_TRUE(plain.ok() && bom.ok()) << (bom.ok() ? "" : bom.error().message);
  EXPECT_EQ(*plain, *bom);
  auto list = detail::parseTumImageList(
      "\xEF\xBB\xBF"
      "1.0 depth/1.png\n",
      "depth.txt");
  ASSERT_TRUE(list.ok()) << list.error().message;
  EXPECT_EQ(list->size(), 1u);
}

TEST(BadPose, NonRigidMatrices) {
  EXPECT_EQ(poseError("2 0 0 0\n0 2 0 0\n0 0 2 0\n0 0 0 1\n"),
            "pose.txt: pose is not a rigid transform (rotation is not orthonormal, |R^T R - I| = "
            "3)");
  EXPECT_EQ(poseError("1 0.5 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"),
            "pose.txt: pose is not a rigid transform (rotation is not orthonormal, |R^T R - I| = "
            "0.5)");
  EXPECT_EQ(poseError("-1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"),
            "pose.txt: pose is not a rigid transform (det R = -1, expected 1)");
  EXPECT_EQ(poseError("1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 1 1\n"),
            "pose.txt: pose is not a rigid transform (last row is [0 0 1 1], not [0 0 0 1])");
  EXPECT_EQ(poseError("0 0 0 0\n0 0 0 0\n0 0 0 0\n0 0 0 1\n"),
            "pose.txt: pose is not a rigid transform (rotation is not orthonormal, |R^T R - I| = "
            "1)");
  // Far from the origin is fine.
  EXPECT_EQ(poseError("1 0 0 1e4\n0 1 0 -1e4\n0 0 1 1e4\n0 0 0 1\n"), "(accepted)");
}

TEST(BadIntrinsics, NotAPinholeMatrix) {
  const auto error = [](std::string_view text) {
    auto K = detail::parseIntrinsicsText(text, "camera-intrinsics.txt", 640, 480);
    return K ? std::string("(accepted)") : K.error().message;
  };
  EXPECT_EQ(error("585 0 320\n0 585 240\n0 0 1\n"), "(accepted)");
  EXPECT_EQ(error(""), "camera-intrinsics.txt: file is empty (expected a 3x3 matrix)");
  EXPECT_EQ(error("585 1 320\n0 585 240\n0 0 1\n"),
            "camera-intrinsics.txt: not a pinhole camera matrix (expected 'fx 0 cx / 0 fy cy / 0 "
            "0 1')");
  EXPECT_EQ(error("-585 0 320\n0 585 240\n0 0 1\n"),
            "camera-intrinsics.txt: focal lengths must be finite and positive (fx=-585, fy=585, "
            "cx=320, cy=240)");
  EXPECT_EQ(error("0 0 320\n0 585 240\n0 0 1\n"),
            "camera-intrinsics.txt: focal lengths must be finite and positive (fx=0, fy=585, "
            "cx=320, cy=240)");
  EXPECT_EQ(error("585 0 nan\n0 585 240\n0 0 1\n"),
            "camera-intrinsics.txt: line 1: 'nan' is not a finite number");
}

TEST(BadIntrinsics, SizeFromTheImage) {
  const auto error = [](std::string_view text, int width_px, int height_px) {
    auto K = detail::parseCameraMatrixText(text, "camera-intrinsics.txt");
    if (!K) return K.error().message;
    EXPECT_EQ(K->width_px, 0);
    EXPECT_EQ(K->height_px, 0);
    auto sized =
        detail::intrinsicsForImage(*K, width_px, height_px, "camera-intrinsics.txt", "depth/1.png");
    if (!sized) return sized.error().message;
    EXPECT_EQ(sized->width_px, width_px);
    EXPECT_EQ(sized->height_px, height_px);
    return std::string("(accepted)");
  };
  EXPECT_EQ(error("585 0 320\n0 585 240\n0 0 1\n", 640, 480), "(accepted)");
  EXPECT_EQ(error("360.9 0 195.7\n0 361.4 139.5\n0 0 1\n", 384, 288), "(accepted)");
  // (0, 0) is inside a 1x1 image but half a pixel off its centre (0.5, 0.5): more than a quarter.
  EXPECT_EQ(
      error("585 0 0\n0 585 0\n0 0 1\n", 1, 1).substr(0, 85),
      "camera-intrinsics.txt: principal point (0, 0) is far from the centre of the 1x1 image");
  EXPECT_EQ(error("585 0 0.25\n0 585 0.75\n0 0 1\n", 1, 1), "(accepted)");
  EXPECT_EQ(error("585 0 320\n0 585 240\n0 0 1\n", 320, 240),
            "camera-intrinsics.txt: principal point (320, 240) is outside the 320x240 image "
            "depth/1.png (the K is for another image size? camera-intrinsics.txt must hold the K "
            "for 320x240 images)");
  EXPECT_EQ(error("585 0 -0.5\n0 585 100\n0 0 1\n", 640, 480).substr(0, 63),
            "camera-intrinsics.txt: principal point (-0.5, 100) is outside t");
  EXPECT_EQ(error("585 1 320\n0 585 240\n0 0 1\n", 640, 480),
            "camera-intrinsics.txt: not a pinhole camera matrix (expected 'fx 0 cx / 0 fy cy / 0 "
            "0 1')");
  EXPECT_EQ(error("-585 0 320\n0 585 240\n0 0 1\n", 640, 480),
            "camera-intrinsics.txt: focal lengths must be finite and positive (fx=-585, fy=585, "
            "cx=320, cy=240)");
  EXPECT_EQ(error("585 0 320\n0 0 240\n0 0 1\n", 640, 480),
            "camera-intrinsics.txt: focal lengths must be finite and positive (fx=585, fy=0, "
            "cx=320, cy=240)");
  EXPECT_EQ(error("585 0 320\n0 585 240\n0 0 1\n", 0, 480),
            "camera-intrinsics.txt: image size 0x480 is not positive");
}

TEST(BadIntrinsics, FocalLengthsOutsideOneToHundredThousandPixels) {
  const auto error = [](std::string_view text, int width_px, int height_px) {
    auto K = detail::parseCameraMatrixText(text, "camera-intrinsics.txt");
    if (!K) return K.error().message;
    auto sized =
        detail::intrinsicsForImage(*K, width_px, height_px, "camera-intrinsics.txt", "depth/1.png");
    return sized ? std::string("(accepted)") : sized.error().message;
  };
  EXPECT_EQ(error("0.5 0 320\n0 585 240\n0 0 1\n", 640, 480),
            "camera-intrinsics.txt: focal lengths must be in [1, 100000] px (fx=0.5, fy=585, "
            "cx=320, cy=240)");
  EXPECT_EQ(error("585 0 320\n0 2e5 240\n0 0 1\n", 640, 480),
            "camera-intrinsics.txt: focal lengths must be in [1, 100000] px (fx=585, fy=200000, "
            "cx=320, cy=240)");
  EXPECT_EQ(error("1 0 320\n0 100000 240\n0 0 1\n", 640, 480), "(accepted)");
  // The sized reader (parseIntrinsicsText) checks the same, and intrinsicsForImage on its own.
  auto K = detail::parseIntrinsicsText("0.001 0 320\n0 0.001 240\n0 0 1\n", "k.txt", 640, 480);
  ASSERT_FALSE(K);
  EXPECT_EQ(K.error().message,
            "k.txt: focal lengths must be in [1, 100000] px (fx=0.001, fy=0.001, cx=320, cy=240)");
  auto sized = detail::intrinsicsForImage(PinholeIntrinsics{0, 0, 1e6, 1e6, 320, 240}, 640, 480,
                                          "k.txt", "d.png");
  ASSERT_FALSE(sized);
  EXPECT_EQ(sized.error().message.substr(0, 46), "k.txt: focal lengths must be in [1, 100000] px");
}

TEST(BadIntrinsics, PrincipalPointFarFromTheCentreMeansAnotherImageSize) {
  // A 640x480 K (cx 318.6, inside 320 columns) on 320x240 images: the old reader took it and
  // every point landed in the wrong place.
  auto K = detail::parseCameraMatrixText("517.3 0 318.6\n0 516.5 255.3\n0 0 1\n",
                                         "t/camera-intrinsics.txt");
  ASSERT_TRUE(K) << K.error().message;
  auto sized = detail::intrinsicsForImage(*K, 320, 240, "t/camera-intrinsics.txt", "t/depth/1.png");
  ASSERT_FALSE(sized);
  EXPECT_EQ(sized.error().message,
            "t/camera-intrinsics.txt: principal point (318.6, 255.3) is outside the 320x240 image "
            "t/depth/1.png (the K is for another image size? camera-intrinsics.txt must hold the "
            "K for 320x240 images)");
  K = detail::parseCameraMatrixText("517.3 0 300\n0 516.5 200\n0 0 1\n", "t/camera-intrinsics.txt");
  ASSERT_TRUE(K);
  sized = detail::intrinsicsForImage(*K, 320, 240, "t/camera-intrinsics.txt", "t/depth/1.png");
  ASSERT_FALSE(sized);
  EXPECT_EQ(sized.error().message,
            "t/camera-intrinsics.txt: principal point (300, 200) is far from the centre of the "
            "320x240 image t/depth/1.png (K: fx=517.3, fy=516.5, cx=300, cy=200; expected |cx - "
            "160| <= 80 and |cy - 120| <= 60): the K probably belongs to another image size; "
            "camera-intrinsics.txt must hold the K for 320x240 images");
  // Only cy off (x fine): still refused; both within a quarter: accepted.
  EXPECT_FALSE(detail::intrinsicsForImage(PinholeIntrinsics{0, 0, 500, 500, 320, 400}, 640, 480,
                                          "k.txt", "d.png"));
  EXPECT_TRUE(detail::intrinsicsForImage(PinholeIntrinsics{0, 0, 500, 500, 480, 120}, 640, 480,
                                         "k.txt", "d.png"));
  // The real datasets' K: NYUv2 dev (384x288), 7-Scenes and TUM (640x480).
  EXPECT_TRUE(detail::intrinsicsForImage(PinholeIntrinsics{0, 0, 360.9, 361.4, 195.7, 139.5}, 384,
                                         288, "k.txt", "d.png"));
  EXPECT_TRUE(detail::intrinsicsForImage(PinholeIntrinsics{0, 0, 585, 585, 320, 240}, 640, 480,
                                         "k.txt", "d.png"));
}

/// A PNG of 68 bytes whose IHDR announces `width` x `height` (8-bit, `color_type` 0 gray or 2
/// RGB), with a tiny IDAT: decoding it would allocate the full image first.
std::string pngClaiming(std::uint32_t width, std::uint32_t height, int bit_depth, int color_type) {
  const auto be32 = [](std::uint32_t v) {
    return std::string{static_cast<char>(v >> 24), static_cast<char>(v >> 16),
                       static_cast<char>(v >> 8), static_cast<char>(v)};
  };
  const auto crc32 = [](const std::string& data) {
    std::uint32_t c = 0xFFFFFFFFu;
    for (const char ch : data) {
      c ^= static_cast<std::uint8_t>(ch);
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return c ^ 0xFFFFFFFFu;
  };
  const auto chunk = [&](const std::string& type, const std::string& data) {
    return be32(static_cast<std::uint32_t>(data.size())) + type + data + be32(crc32(type + data));
  };
  std::string ihdr = be32(width) + be32(height);
  ihdr += static_cast<char>(bit_depth);
  ihdr += static_cast<char>(color_type);
  ihdr += std::string(3, '\0');
  const std::string idat("\x78\x9c\x63\x00\x00\x00\x01\x00\x01", 9);  // zlib of one 0 byte
  return std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", ihdr) + chunk("IDAT", idat) +
         chunk("IEND", "");
}

/// A JPEG header (SOI, APP0, SOF0) announcing `width` x `height`, then EOI.
std::string jpegClaiming(std::uint16_t width, std::uint16_t height) {
  std::string j("\xFF\xD8", 2);
  j += std::string("\xFF\xE0\x00\x10JFIF\x00\x01\x01\x00\x00\x01\x00\x01\x00\x00", 18);
  j += std::string("\xFF\xC0\x00\x11\x08", 5);
  j += {static_cast<char>(height >> 8), static_cast<char>(height & 0xFF),
        static_cast<char>(width >> 8), static_cast<char>(width & 0xFF)};
  j += std::string("\x03\x01\x22\x00\x02\x11\x01\x03\x11\x01", 10);
  j += std::string("\xFF\xD9", 2);
  return j;
}

TEST(BadImages, HeadersAreReadWithoutDecoding) {
  const std::string png = pngClaiming(20000, 20000, 8, 2);
  auto size =
      detail::imageSizeFromHeader(reinterpret_cast<const std::uint8_t*>(png.data()), png.size());
  ASSERT_TRUE(size);
  EXPECT_EQ(size->width_px, 20000);
  EXPECT_EQ(size->height_px, 20000);
  const std::string jpeg = jpegClaiming(640, 480);
  size =
      detail::imageSizeFromHeader(reinterpret_cast<const std::uint8_t*>(jpeg.data()), jpeg.size());
  ASSERT_TRUE(size);
  EXPECT_EQ(size->width_px, 640);
  EXPECT_EQ(size->height_px, 480);
  // A real encoder's JPEG (with its own APPn / DQT / SOF layout) and PNG.
  for (const char* ext : {".jpg", ".png"}) {
    std::vector<std::uint8_t> encoded;
    ASSERT_TRUE(cv::imencode(ext, cv::Mat(37, 53, CV_8UC3, cv::Scalar(1, 2, 3)), encoded));
    size = detail::imageSizeFromHeader(encoded.data(), encoded.size());
    ASSERT_TRUE(size) << ext;
    EXPECT_EQ(size->width_px, 53) << ext;
    EXPECT_EQ(size->height_px, 37) << ext;
  }
  // Not an image, cut headers: no size (the decoder reports them).
  for (const std::string& bad : {std::string("GIF89a"), png.substr(0, 20), jpeg.substr(0, 22),
                                 std::string("\xFF\xD8\xFF\xE0\x00\x00", 6)}) {
    EXPECT_FALSE(
        detail::imageSizeFromHeader(reinterpret_cast<const std::uint8_t*>(bad.data()), bad.size()));
  }
}

TEST(BadTumList, LinesAndTimestamps) {
  const auto error = [](std::string_view text) {
    auto list = detail::parseTumImageList(text, "depth.txt");
    return list ? std::string("(accepted)") : list.error().message;
  };
  EXPECT_EQ(error(""), "(accepted)");  // an empty list: the folder then has no usable frames
  EXPECT_EQ(error("# comment\n1.0 depth/1.png\n2.0 depth/2.png\n"), "(accepted)");
  EXPECT_EQ(error("1.0\n"), "depth.txt: line 1: expected 'timestamp filename', found 1 fields");
  EXPECT_EQ(error("1.0 a.png b.png\n"),
            "depth.txt: line 1: expected 'timestamp filename', found 3 fields");
  EXPECT_EQ(error("abc depth/1.png\n"), "depth.txt: line 1: 'abc' is not a timestamp");
  EXPECT_EQ(error("nan depth/1.png\n"), "depth.txt: line 1: 'nan' is not a timestamp");
  EXPECT_EQ(error("1.0 a.png\n# gap\n\n1.0 b.png\n"),
            "depth.txt: line 4: timestamp 1.000000 repeats line 1");
  EXPECT_EQ(error("2.5 a.png\n1.5 b.png\n"),
            "depth.txt: line 2: timestamp 1.500000 is earlier than 2.500000 on line 1 "
            "(timestamps must increase)");
}

TEST(BadTumGroundTruth, LinesQuaternionsAndTimestamps) {
  const auto error = [](std::string_view text) {
    auto poses = detail::parseTumGroundTruth(text, "groundtruth.txt");
    return poses ? std::string("(accepted)") : poses.error().message;
  };
  EXPECT_EQ(error("1.0 0 0 0 0 0 0 1\n"), "(accepted)");
  EXPECT_EQ(error("1.0 0 0 0 0 0 0\n"),
            "groundtruth.txt: line 1: expected 'timestamp tx ty tz qx qy qz qw', found 7 fields");
  EXPECT_EQ(error("1.0 0 0 0 0 0 0 1 9\n"),
            "groundtruth.txt: line 1: expected 'timestamp tx ty tz qx qy qz qw', found 9 fields");
  EXPECT_EQ(error("1.0 0 0 x 0 0 0 1\n"), "groundtruth.txt: line 1: 'x' is not a finite number");
  EXPECT_EQ(error("1.0 0 0 0 0 0 0 inf\n"),
            "groundtruth.txt: line 1: 'inf' is not a finite number");
  EXPECT_EQ(error("1.0 0 0 0 0 0 0 0\n"),
            "groundtruth.txt: line 1: quaternion norm is 0, expected 1");
  EXPECT_EQ(error("1.0 0 0 0 0 0 0 2\n"),
            "groundtruth.txt: line 1: quaternion norm is 2, expected 1");
  EXPECT_EQ(error("1.0 0 0 0 0 0 0 1\n1.0 1 0 0 0 0 0 1\n"),
            "groundtruth.txt: line 2: timestamp 1.000000 repeats line 1");
  EXPECT_EQ(error("2.0 0 0 0 0 0 0 1\n1.0 1 0 0 0 0 0 1\n"),
            "groundtruth.txt: line 2: timestamp 1.000000 is earlier than 2.000000 on line 1 "
            "(timestamps must increase)");
}

/// A one-frame 7-Scenes folder with synthetic images (no ../shared needed).
class TinySevenScenes : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("sonomap_bad_io_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    write("camera-intrinsics.txt", "585 0 32\n0 585 24\n0 0 1\n");
    write("frame-000000.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
    cv::Mat depth(48, 64, CV_16UC1, cv::Scalar(1500));
    depth.at<std::uint16_t>(0, 0) = 0;
    depth.at<std::uint16_t>(0, 1) = 65535;
    writeDepth(depth);
    cv::imwrite((dir_ / "frame-000000.color.jpg").string(),
                cv::Mat(48, 64, CV_8UC3, cv::Scalar(10, 20, 30)));
  }
  void TearDown() override { fs::remove_all(dir_); }
  void write(const std::string& file, const std::string& text) {
    std::ofstream(dir_ / file, std::ios::binary) << text;
  }
  void writeDepth(const cv::Mat& depth) {
    ASSERT_TRUE(cv::imwrite((dir_ / "frame-000000.depth.png").string(), depth));
  }
  Expected<Frame> readFrame() {
    SevenScenesOptions options;
    options.registration = ColorRegistration::kSameIndex;
    auto source = SevenScenesSource::open(dir_, options);
    if (!source) return source.error();
    return (*source)->read(0);
  }
  std::string readError() {
    auto frame = readFrame();
    return frame ? std::string("(accepted)") : frame.error().message;
  }
  std::string path(const std::string& file) const { return (dir_ / file).string(); }
  fs::path dir_;
};

TEST_F(TinySevenScenes, ZeroAndSaturatedDepthAreInvalid) {
  auto frame = readFrame();
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  EXPECT_EQ(frame->depth_m(0, 0), 0.0f);  // raw 0: no reading
  EXPECT_EQ(frame->depth_m(1, 0), 0.0f);  // raw 65535: Kinect saturation
  EXPECT_FLOAT_EQ(frame->depth_m(2, 0), 1.5f);
  CloudStats stats;
  auto cloud = depthToCloud(*frame, {}, &stats);
  ASSERT_TRUE(cloud.ok());
  EXPECT_EQ(stats.invalid_depth, 2u);
  EXPECT_EQ(stats.valid, 64u * 48u - 2u);
}

TEST_F(TinySevenScenes, FrameWithoutValidDepthGivesAnEmptyCloud) {
  writeDepth(cv::Mat(48, 64, CV_16UC1, cv::Scalar(0)));
  auto frame = readFrame();
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  CloudStats stats;
  auto cloud = depthToCloud(*frame, {}, &stats);
  ASSERT_TRUE(cloud.ok());
  EXPECT_EQ(cloud->size(), 0u);
  EXPECT_EQ(stats.valid, 0u);
  EXPECT_EQ(stats.invalid_depth, 64u * 48u);
}

TEST_F(TinySevenScenes, DepthOfTheWrongBitDepthOrChannels) {
  writeDepth(cv::Mat(48, 64, CV_8UC1, cv::Scalar(7)));
  EXPECT_EQ(readError(),
            path("frame-000000.depth.png") +
                ": depth PNG must be single-channel 16-bit, got 1 channel(s) of 8 bits");
  writeDepth(cv::Mat(48, 64, CV_16UC3, cv::Scalar(7, 7, 7)));
  EXPECT_EQ(readError(),
            path("frame-000000.depth.png") +
                ": depth PNG must be single-channel 16-bit, got 3 channel(s) of 16 bits");
}

TEST_F(TinySevenScenes, DepthFileProblems) {
  write("frame-000000.depth.png", "");
  EXPECT_EQ(readError(), path("frame-000000.depth.png") +
                             ": not a PNG file (0 bytes; depth must be a 16-bit PNG)");
  write("frame-000000.depth.png", std::string("\x89PNG\r\n\x1a\n", 8) + "garbage");
  EXPECT_EQ(readError(), path("frame-000000.depth.png") +
                             ": cannot decode depth PNG (15 bytes; truncated or corrupt)");
}

TEST_F(TinySevenScenes, ColorSizeDifferentFromDepth) {
  cv::imwrite(path("frame-000000.color.jpg"), cv::Mat(24, 32, CV_8UC3, cv::Scalar(1, 2, 3)));
  EXPECT_EQ(readError(), path("frame-000000.color.jpg") +
                             ": color image is 32x24 but the depth image frame-000000.depth.png "
                             "is 64x48");
}

TEST_F(TinySevenScenes, ColorFileProblems) {
  write("frame-000000.color.jpg", "");
  EXPECT_EQ(readError(), path("frame-000000.color.jpg") + ": file is empty");
  write("frame-000000.color.jpg", "not an image at all");
  EXPECT_EQ(readError(), path("frame-000000.color.jpg") +
                             ": cannot decode image (19 bytes; corrupt or not an image)");
  write("frame-000000.color.jpg", std::string("\xFF\xD8\xFF\xE0", 4) + std::string(100, 'x'));
  EXPECT_EQ(readError(), path("frame-000000.color.jpg") +
                             ": truncated JPEG (no end-of-image marker after 104 bytes)");
}

TEST_F(TinySevenScenes, PoseAndIntrinsicsProblemsNameTheFile) {
  write("frame-000000.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n");
  EXPECT_EQ(readError(), path("frame-000000.pose.txt") +
                             ": line 3: file ends after 3 of 4 matrix rows (truncated?)");
  write("frame-000000.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 3 0\n0 0 0 1\n");
  EXPECT_EQ(readError(), path("frame-000000.pose.txt") +
                             ": pose is not a rigid transform (rotation is not orthonormal, |R^T R "
                             "- I| = 8)");
  fs::remove(dir_ / "frame-000000.pose.txt");
  EXPECT_EQ(readError(), path("frame-000000.pose.txt") +
                             ": file not found (frame 0 has a depth image but no pose.txt file)");
  write("camera-intrinsics.txt", "");
  EXPECT_EQ(readError(), path("camera-intrinsics.txt") + ": file is empty (expected a 3x3 matrix)");
  fs::remove(dir_ / "camera-intrinsics.txt");
  EXPECT_EQ(readError(), path("camera-intrinsics.txt") + ": file not found");
}

/// A TUM folder of two frames, synthetic images.
class TinyTum : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("sonomap_bad_tum_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "rgb");
    fs::create_directories(dir_ / "depth");
    write("rgb.txt", "1.00 rgb/1.png\n2.00 rgb/2.png\n");
    write("depth.txt", "1.01 depth/1.png\n2.01 depth/2.png\n");
    write("groundtruth.txt", "0.5 0 0 0 0 0 0 1\n2.5 1 0 0 0 0 0 1\n");
    for (const char* n : {"1", "2"}) {
      cv::imwrite((dir_ / "rgb" / (std::string(n) + ".png")).string(),
                  cv::Mat(480, 640, CV_8UC3, cv::Scalar(1, 2, 3)));
      cv::imwrite((dir_ / "depth" / (std::string(n) + ".png")).string(),
                  cv::Mat(480, 640, CV_16UC1, cv::Scalar(5000)));
    }
  }
  void TearDown() override { fs::remove_all(dir_); }
  void write(const std::string& file, const std::string& text) {
    std::ofstream(dir_ / file, std::ios::binary) << text;
  }
  std::string openError() {
    TumOptions options;
    options.max_pose_gap_s = 10.0;
    auto source = TumSource::open(dir_, options);
    return source ? std::string("(accepted)") : source.error().message;
  }
  std::string path(const std::string& file) const { return (dir_ / file).string(); }
  fs::path dir_;
};

TEST_F(TinyTum, GoodFolderOpens) { EXPECT_EQ(openError(), "(accepted)"); }

TEST_F(TinyTum, ListProblemsNameFileAndLine) {
  write("depth.txt", "1.01 depth/1.png\n1.01 depth/2.png\n");
  EXPECT_EQ(openError(), path("depth.txt") + ": line 2: timestamp 1.010000 repeats line 1");
  write("depth.txt", "1.01\n");
  EXPECT_EQ(openError(),
            path("depth.txt") + ": line 1: expected 'timestamp filename', found 1 fields");
  write("depth.txt", "");
  write("rgb.txt", "2.0 rgb/2.png\n1.0 rgb/1.png\n");
  EXPECT_EQ(openError(), path("rgb.txt") +
                             ": line 2: timestamp 1.000000 is earlier than 2.000000 on line 1 "
                             "(timestamps must increase)");
}

TEST_F(TinyTum, NoPosesOrNoUsableFrames) {
  write("groundtruth.txt", "# nothing\n");
  EXPECT_EQ(openError(),
            path("groundtruth.txt") + ": no poses (a TUM folder needs ground-truth poses to map)");
  write("groundtruth.txt", "100 0 0 0 0 0 0 1\n101 0 0 0 0 0 0 1\n");
  EXPECT_EQ(openError(), dir_.string() +
                             ": no usable frames: 2 depth images, 0 without an rgb image within "
                             "0.02 s, 2 without a ground-truth pose");
  fs::remove(dir_ / "groundtruth.txt");
  EXPECT_EQ(openError(), path("groundtruth.txt") + ": file not found");
}

TEST_F(TinyTum, ImageSizeMismatches) {
  cv::imwrite(path("depth/1.png"), cv::Mat(240, 320, CV_16UC1, cv::Scalar(5000)));
  TumOptions options;
  options.max_pose_gap_s = 10.0;
  auto source = TumSource::open(dir_, options);
  ASSERT_TRUE(source.ok()) << source.error().message;
  auto frame = (*source)->read(0);
  ASSERT_FALSE(frame.ok());
  EXPECT_EQ(frame.error().message, path("rgb/1.png") +
                                       ": color image is 640x480 but the depth image " +
                                       path("depth/1.png") + " is 320x240");
  cv::imwrite(path("depth/2.png"), cv::Mat(240, 320, CV_16UC1, cv::Scalar(5000)));
  cv::imwrite(path("rgb/2.png"), cv::Mat(240, 320, CV_8UC3, cv::Scalar(1, 2, 3)));
  auto small = (*source)->read(1);
  ASSERT_FALSE(small.ok());
  EXPECT_EQ(small.error().message,
            path("depth/2.png") + ": image is 320x240 but " + dir_.string() +
                " has no camera-intrinsics.txt and the default TUM intrinsics are for 640x480; "
                "add camera-intrinsics.txt (a 3x3 K 'fx 0 cx / 0 fy cy / 0 0 1' for 320x240 "
                "images) to the folder");
}

TEST_F(TinySevenScenes, DecompressionBombsAreRefusedBeforeDecoding) {
  // 20000x20000 announced in ~70 bytes: the old readers let OpenCV allocate 0.8-1.2 GB first.
  write("frame-000000.depth.png", pngClaiming(20000, 20000, 16, 0));
  EXPECT_EQ(readError(), path("frame-000000.depth.png") +
                             ": image is 20000x20000 (400.0 megapixels), above the limit of 64 "
                             "megapixels");
  writeDepth(cv::Mat(48, 64, CV_16UC1, cv::Scalar(1500)));
  write("frame-000000.color.jpg", pngClaiming(20000, 20000, 8, 2));
  EXPECT_EQ(readError(), path("frame-000000.color.jpg") +
                             ": image is 20000x20000 (400.0 megapixels), above the limit of 64 "
                             "megapixels");
  write("frame-000000.color.jpg", jpegClaiming(65000, 65000));
  EXPECT_EQ(readError(), path("frame-000000.color.jpg") +
                             ": image is 65000x65000 (4225.0 megapixels), above the limit of 64 "
                             "megapixels");
  // Few pixels but a side beyond any sensor: frames are refused, labels only by pixel count.
  write("frame-000000.color.jpg", pngClaiming(9000, 10, 8, 2));
  EXPECT_EQ(readError(), path("frame-000000.color.jpg") +
                             ": image is 9000x10, above the limit of 8192 pixels on a side for "
                             "depth and color frames");
  write("frame-000000.depth.png", pngClaiming(10, 9000, 16, 0));
  EXPECT_EQ(readError(), path("frame-000000.depth.png") +
                             ": image is 10x9000, above the limit of 8192 pixels on a side for "
                             "depth and color frames");
  write("labels.png", pngClaiming(20000, 20000, 8, 0));
  auto labels = detail::readLabelImage(dir_ / "labels.png");
  ASSERT_FALSE(labels);
  EXPECT_EQ(labels.error().message, path("labels.png") +
                                        ": image is 20000x20000 (400.0 megapixels), above the "
                                        "limit of 64 megapixels");
  write("labels.png", pngClaiming(9000, 10, 8, 0));  // no side limit: the decoder's verdict
  labels = detail::readLabelImage(dir_ / "labels.png");
  ASSERT_FALSE(labels);
  EXPECT_EQ(labels.error().message.find("above the limit"), std::string::npos);
}

}  // namespace
}  // namespace sonomap::io
