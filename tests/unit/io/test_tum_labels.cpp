// TUM folders of any image size (camera-intrinsics.txt, default intrinsics) and ground-truth
// label images (labels.txt or labels/), on small synthetic folders and on ../shared NYUv2 frames.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "sonomap/core/category.hpp"
#include "sonomap/io/rgbd_to_cloud.hpp"
#include "sonomap/io/tum_rgbd.hpp"
#include "support/shared_data.hpp"

namespace sonomap::io {
namespace {

namespace fs = std::filesystem;

#define EXPECT_MENTIONS(message, part) \
  EXPECT_NE((message).find(part), std::string::npos) << "message: " << (message)

/// A TUM folder with two frames (depth/rgb at t = 1 and t = 2, identity poses) of a given size;
/// depth is a plane at 2 m with pixel (100, 50) at 1 m. No camera-intrinsics.txt, no labels.
class SizedTumFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("sonomap_tum_labels_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name()) /
           "recording";
    fs::remove_all(dir_.parent_path());
    fs::create_directories(dir_ / "rgb");
    fs::create_directories(dir_ / "depth");
  }
  void TearDown() override { fs::remove_all(dir_.parent_path()); }

  void makeFrames(int width_px, int height_px) {
    write("rgb.txt",
          "# timestamp filename\n1.000000 rgb/1.000000.png\n2.000000 rgb/2.000000.png\n");
    write("depth.txt",
          "# timestamp filename\n1.000000 depth/1.000000.png\n2.000000 depth/2.000000.png\n");
    write("groundtruth.txt",
          "0.95 0 0 0 0 0 0 1\n1.05 0 0 0 0 0 0 1\n1.95 0 0 0 0 0 0 1\n2.05 0 0 0 0 0 0 1\n");
    for (const char* t : {"1.000000", "2.000000"}) {
      cv::imwrite((dir_ / "rgb" / (std::string(t) + ".png")).string(),
                  cv::Mat(height_px, width_px, CV_8UC3, cv::Scalar(30, 20, 10)));
      cv::Mat depth(height_px, width_px, CV_16UC1, cv::Scalar(10000));
      if (height_px > 50 && width_px > 100) depth.at<std::uint16_t>(50, 100) = 5000;
      cv::imwrite((dir_ / "depth" / (std::string(t) + ".png")).string(), depth);
    }
  }
  /// A label image: category (x + y) % 8, except pixel (3, 2) = 255.
  static cv::Mat labelImage(int width_px, int height_px) {
    cv::Mat labels(height_px, width_px, CV_8UC1);
    for (int y = 0; y < height_px; ++y)
      for (int x = 0; x < width_px; ++x) labels.at<std::uint8_t>(y, x) = (x + y) % 8;
    labels.at<std::uint8_t>(2, 3) = 255;
    return labels;
  }
  void writeLabel(const std::string& file, const cv::Mat& image) {
    fs::create_directories((dir_ / file).parent_path());
    ASSERT_TRUE(cv::imwrite((dir_ / file).string(), image));
  }
  void write(const std::string& file, const std::string& text) {
    std::ofstream(dir_ / file, std::ios::binary) << text;
  }
  std::unique_ptr<TumSource> open() {
    auto source = TumSource::open(dir_);
    EXPECT_TRUE(source.ok()) << source.error().message;
    return source ? std::move(*source) : nullptr;
  }
  std::string labelsError(std::size_t position) {
    auto source = open();
    if (!source) return "(open failed)";
    auto labels = source->readLabels(position);
    return labels ? std::string("(accepted)") : labels.error().message;
  }
  fs::path dir_;
};

TEST_F(SizedTumFolder, Reads384x288WithMatchingIntrinsics) {
  makeFrames(384, 288);
  write("camera-intrinsics.txt", "360.9 0 195.7\n0 361.4 139.5\n0 0 1\n");
  auto source = open();
  ASSERT_TRUE(source);
  EXPECT_EQ(source->intrinsics().width_px, 0);  // the size is each frame's
  auto frame = source->read(0);
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  EXPECT_EQ(frame->depth_m.width(), 384);
  EXPECT_EQ(frame->depth_m.height(), 288);
  EXPECT_EQ(frame->intrinsics.width_px, 384);
  EXPECT_EQ(frame->intrinsics.height_px, 288);
  EXPECT_DOUBLE_EQ(frame->intrinsics.fx_px, 360.9);
  EXPECT_DOUBLE_EQ(frame->intrinsics.cy_px, 139.5);
  EXPECT_TRUE(frame->categories.empty());

  auto cloud = depthToCloud(*frame);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  ASSERT_EQ(cloud->size(), 384u * 288u);
  const std::size_t k = 50 * 384 + 100;
  ASSERT_EQ(cloud->pixel_index[k], k);
  const Eigen::Vector3d p_S((100 - 195.7) / 360.9, (50 - 139.5) / 361.4, 1.0);
  EXPECT_TRUE(cloud->points[k].cast<double>().isApprox(p_S, 1e-6));
}

TEST_F(SizedTumFolder, PrincipalPointOutsideTheImageIsAnError) {
  makeFrames(384, 288);
  write("camera-intrinsics.txt", "525 0 400\n0 525 139.5\n0 0 1\n");
  auto source = open();
  ASSERT_TRUE(source);
  auto frame = source->read(0);
  ASSERT_FALSE(frame.ok());
  const std::string& m = frame.error().message;
  EXPECT_MENTIONS(m, "camera-intrinsics.txt: principal point (400, 139.5)");
  EXPECT_MENTIONS(m, "384x288");
  EXPECT_MENTIONS(m, "1.000000.png");
  write("camera-intrinsics.txt", "525 0 100\n0 525 -3\n0 0 1\n");
  EXPECT_MENTIONS(open()->read(1).error().message, "principal point (100, -3)");
  // Focal lengths are still checked by open().
  write("camera-intrinsics.txt", "-525 0 100\n0 525 100\n0 0 1\n");
  auto bad = TumSource::open(dir_);
  ASSERT_FALSE(bad.ok());
  EXPECT_MENTIONS(bad.error().message, "camera-intrinsics.txt: focal lengths must be finite");
}

TEST_F(SizedTumFolder, DefaultIntrinsicsNeed640x480) {
  makeFrames(320, 240);
  auto source = open();
  ASSERT_TRUE(source);
  auto frame = source->read(0);
  ASSERT_FALSE(frame.ok());
  const std::string& m = frame.error().message;
  EXPECT_MENTIONS(m, (dir_ / "depth" / "1.000000.png").string() + ": image is 320x240");
  EXPECT_MENTIONS(m, dir_.string() + " has no camera-intrinsics.txt");
  EXPECT_MENTIONS(m, "640x480");
  EXPECT_MENTIONS(m, "add camera-intrinsics.txt (a 3x3 K");
  EXPECT_MENTIONS(m, "for 320x240 images");
  // A K file makes the same images readable.
  write("camera-intrinsics.txt", "262.5 0 159.5\n0 262.5 119.5\n0 0 1\n");
  auto with_k = open()->read(0);
  ASSERT_TRUE(with_k.ok()) << with_k.error().message;
  EXPECT_EQ(with_k->intrinsics.width_px, 320);
}

TEST_F(SizedTumFolder, NoLabels) {
  makeFrames(64, 48);
  write("camera-intrinsics.txt", "50 0 32\n0 50 24\n0 0 1\n");
  auto source = open();
  ASSERT_TRUE(source);
  EXPECT_FALSE(source->hasLabels());
  auto labels = source->readLabels(0);
  ASSERT_FALSE(labels.ok());
  EXPECT_MENTIONS(labels.error().message, "no ground-truth labels");
  EXPECT_FALSE(source->readLabels(2).ok());  // out of range
}

TEST_F(SizedTumFolder, LabelsFromLabelsTxt) {
  makeFrames(64, 48);
  write("camera-intrinsics.txt", "50 0 32\n0 50 24\n0 0 1\n");
  // Frame 1 takes the nearest label image (2.01, 10 ms away; 2.05 is 50 ms away).
  write("labels.txt",
        "# timestamp filename\n1.000000 gt/one.png\n2.010000 gt/two.png\n"
        "2.050000 gt/late.png\n");
  cv::Mat two = labelImage(64, 48);
  two.at<std::uint8_t>(10, 20) = 4;
  writeLabel("gt/one.png", labelImage(64, 48));
  writeLabel("gt/two.png", two);
  writeLabel("gt/late.png", cv::Mat(48, 64, CV_8UC1, cv::Scalar(9)));          // never read
  writeLabel("labels/1.000000.png", cv::Mat(48, 64, CV_8UC1, cv::Scalar(9)));  // labels.txt wins
  auto source = open();
  ASSERT_TRUE(source);
  EXPECT_TRUE(source->hasLabels());
  EXPECT_EQ(source->entries()[1].label_path, dir_ / "gt/two.png");
  auto a = source->readLabels(0);
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_EQ(a->width(), 64);
  EXPECT_EQ(a->height(), 48);
  EXPECT_EQ((*a)(5, 1), 6);
  EXPECT_EQ((*a)(3, 2), kUnknownLabel);
  auto b = source->readLabels(1);
  ASSERT_TRUE(b.ok()) << b.error().message;
  EXPECT_EQ((*b)(20, 10), 4);
  // Labels never reach the frame.
  auto frame = source->read(0);
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  EXPECT_TRUE(frame->categories.empty());
}

TEST_F(SizedTumFolder, LabelsFromLabelsFolder) {
  makeFrames(64, 48);
  write("camera-intrinsics.txt", "50 0 32\n0 50 24\n0 0 1\n");
  cv::Mat two = labelImage(64, 48);
  two.at<std::uint8_t>(47, 63) = 7;
  writeLabel("labels/1.000000.png", labelImage(64, 48));
  writeLabel("labels/2.000000.png", two);
  auto source = open();
  ASSERT_TRUE(source);
  EXPECT_TRUE(source->hasLabels());
  auto a = source->readLabels(0);
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_EQ((*a)(0, 0), 0);
  EXPECT_EQ((*a)(7, 0), 7);
  EXPECT_EQ((*a)(3, 2), kUnknownLabel);
  auto b = source->readLabels(1);
  ASSERT_TRUE(b.ok()) << b.error().message;
  EXPECT_EQ((*b)(63, 47), 7);
}

TEST_F(SizedTumFolder, LabelErrorsNameTheFileAndFrame) {
  makeFrames(64, 48);
  write("camera-intrinsics.txt", "50 0 32\n0 50 24\n0 0 1\n");
  const std::string one = (dir_ / "labels" / "1.000000.png").string();
  const std::string two = (dir_ / "labels" / "2.000000.png").string();

  // Missing file (labels/ folder): frame 1 has none.
  writeLabel("labels/1.000000.png", labelImage(64, 48));
  EXPECT_EQ(labelsError(0), "(accepted)");
  std::string m = labelsError(1);
  EXPECT_MENTIONS(m, two + ": file not found (the label image of frame 1");

  // Wrong size.
  writeLabel("labels/2.000000.png", labelImage(32, 24));
  m = labelsError(1);
  EXPECT_MENTIONS(m, two + ": label image is 32x24 but the depth image");
  EXPECT_MENTIONS(m, "2.000000.png of frame 1 is 64x48");

  // A value that is not a category id.
  cv::Mat nine = labelImage(64, 48);
  nine.at<std::uint8_t>(7, 5) = 9;
  writeLabel("labels/1.000000.png", nine);
  m = labelsError(0);
  EXPECT_MENTIONS(m, one + ": pixel (5, 7) has label 9, not a category id (0..7, or 255");
  EXPECT_MENTIONS(m, "frame 0");

  // 16-bit and color PNGs.
  writeLabel("labels/1.000000.png", cv::Mat(48, 64, CV_16UC1, cv::Scalar(1)));
  m = labelsError(0);
  EXPECT_MENTIONS(m, one +
                         ": label PNG must be single-channel 8-bit (category ids), got 1 "
                         "channel(s) of 16 bits");
  EXPECT_MENTIONS(m, "frame 0");
  writeLabel("labels/1.000000.png", cv::Mat(48, 64, CV_8UC3, cv::Scalar(1, 2, 3)));
  m = labelsError(0);
  EXPECT_MENTIONS(m, one +
                         ": label PNG must be single-channel 8-bit (category ids), got 3 "
                         "channel(s) of 8 bits");

  // Not a PNG / truncated.
  write("labels/1.000000.png", "hello");
  m = labelsError(0);
  EXPECT_MENTIONS(m, one + ": not a PNG file (5 bytes; label must be a single-channel 8-bit PNG)");
  EXPECT_MENTIONS(m, "frame 0");
  writeLabel("labels/1.000000.png", labelImage(64, 48));
  fs::resize_file(dir_ / "labels" / "1.000000.png",
                  fs::file_size(dir_ / "labels" / "1.000000.png") / 2);
  m = labelsError(0);
  EXPECT_MENTIONS(m, one + ": cannot decode label PNG");

  // labels.txt without an entry near frame 1 (2.5 is 0.5 s away).
  write("labels.txt", "1.000000 labels/1.000000.png\n2.500000 labels/2.000000.png\n");
  writeLabel("labels/1.000000.png", labelImage(64, 48));
  EXPECT_EQ(labelsError(0), "(accepted)");
  m = labelsError(1);
  EXPECT_MENTIONS(m, (dir_ / "labels.txt").string() + ": no label image within 0.02 s of frame 1");
  EXPECT_MENTIONS(m, "2.000000.png");
  // labels.txt naming a missing file.
  write("labels.txt", "1.000000 labels/gone.png\n");
  EXPECT_MENTIONS(labelsError(0), (dir_ / "labels" / "gone.png").string() +
                                      ": file not found (the label image of frame 0");
  // A malformed labels.txt fails open() with the file and line.
  write("labels.txt", "1.000000 labels/1.000000.png\nabc labels/2.000000.png\n");
  auto bad = TumSource::open(dir_);
  ASSERT_FALSE(bad.ok());
  EXPECT_MENTIONS(bad.error().message, "labels.txt: line 2: 'abc' is not a timestamp");
}

TEST(NyuV2Dev, Train0ReadsWithLabels) {
  SONOMAP_REQUIRE_SHARED(folder, "data/nyuv2-dev/train0");
  auto source = TumSource::open(folder);
  ASSERT_TRUE(source.ok()) << source.error().message;
  ASSERT_EQ((*source)->size(), 1u);
  auto frame = (*source)->read(0);
  ASSERT_TRUE(frame.ok()) << frame.error().message;
  EXPECT_EQ(frame->depth_m.width(), 384);
  EXPECT_EQ(frame->depth_m.height(), 288);
  EXPECT_EQ(frame->color.width(), 384);
  EXPECT_EQ(frame->intrinsics.width_px, 384);
  EXPECT_EQ(frame->intrinsics.height_px, 288);
  EXPECT_NEAR(frame->intrinsics.fx_px, 360.9446, 1e-9);
  EXPECT_NEAR(frame->intrinsics.cx_px, 195.7313, 1e-9);
  EXPECT_TRUE(frame->categories.empty());
  auto cloud = depthToCloud(*frame);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  EXPECT_GT(cloud->size(), 0u);

  ASSERT_TRUE((*source)->hasLabels());
  auto labels = (*source)->readLabels(0);
  ASSERT_TRUE(labels.ok()) << labels.error().message;
  ASSERT_EQ(labels->width(), 384);
  ASSERT_EQ(labels->height(), 288);
  std::size_t unknown = 0;
  for (const std::uint8_t v : labels->pixels()) {
    ASSERT_TRUE(v < kNumCategories || v == kUnknownLabel) << static_cast<int>(v);
    unknown += v == kUnknownLabel;
  }
  EXPECT_LT(static_cast<double>(unknown) / labels->size(), 0.9);
}

}  // namespace
}  // namespace sonomap::io
