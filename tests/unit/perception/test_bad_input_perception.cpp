// Bad images for the perception readers (docs/reliability.md): exact messages naming the file.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "sonomap/perception/label_image.hpp"

namespace sonomap::perception {
namespace {

namespace fs = std::filesystem;

/// A PNG of ~70 bytes whose IHDR announces `width` x `height` 8-bit RGB, with a tiny IDAT:
/// decoding it would allocate the whole image first.
std::string pngClaiming(std::uint32_t width, std::uint32_t height) {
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
  const std::string ihdr = be32(width) + be32(height) + std::string("\x08\x02\x00\x00\x00", 5);
  const std::string idat("\x78\x9c\x63\x00\x00\x00\x01\x00\x01", 9);  // zlib of one 0 byte
  return std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", ihdr) + chunk("IDAT", idat) +
         chunk("IEND", "");
}

/// A JPEG header (SOI, APP0, SOF2 progressive) announcing `width` x `height`, then EOI.
std::string jpegClaiming(std::uint16_t width, std::uint16_t height) {
  std::string j("\xFF\xD8", 2);
  j += std::string("\xFF\xE0\x00\x10JFIF\x00\x01\x01\x00\x00\x01\x00\x01\x00\x00", 18);
  j += std::string("\xFF\xC2\x00\x11\x08", 5);
  j += {static_cast<char>(height >> 8), static_cast<char>(height & 0xFF),
        static_cast<char>(width >> 8), static_cast<char>(width & 0xFF)};
  j += std::string("\x03\x01\x22\x00\x02\x11\x01\x03\x11\x01", 10);
  j += std::string("\xFF\xD9", 2);
  return j;
}

class BadImageFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("sonomap_bad_perception_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& file, const std::string& bytes) {
    std::ofstream(dir_ / file, std::ios::binary) << bytes;
    return (dir_ / file).string();
  }
  std::string readError(const std::string& path) {
    auto image = readColorImage(path);
    return image ? std::string("(accepted)") : image.error().message;
  }
  fs::path dir_;
};

TEST_F(BadImageFiles, DecompressionBombsAreRefusedBeforeDecoding) {
  // `sonomap segment` on a 1 MB PNG of 20000x20000 used to let OpenCV allocate gigabytes.
  const std::string png = write("bomb.png", pngClaiming(20000, 20000));
  EXPECT_EQ(readError(png),
            png + ": image is 20000x20000 (400.0 megapixels), above the limit of 64 megapixels");
  const std::string jpeg = write("bomb.jpg", jpegClaiming(60000, 20000));
  EXPECT_EQ(readError(jpeg),
            jpeg + ": image is 60000x20000 (1200.0 megapixels), above the limit of 64 megapixels");
  // At the limit the header passes (and the tiny IDAT is what fails).
  const std::string edge = write("edge.png", pngClaiming(8000, 8000));
  EXPECT_EQ(readError(edge), edge + ": not an image OpenCV can decode");
}

TEST_F(BadImageFiles, RealImagesStillReadAndOtherProblemsKeepTheirMessages) {
  for (const char* name : {"ok.png", "ok.jpg", "ok.bmp"}) {
    const std::string path = (dir_ / name).string();
    ASSERT_TRUE(cv::imwrite(path, cv::Mat(24, 32, CV_8UC3, cv::Scalar(30, 20, 10))));
    auto image = readColorImage(path);
    ASSERT_TRUE(image) << image.error().message;
    EXPECT_EQ(image->width(), 32);
    EXPECT_EQ(image->height(), 24);
    EXPECT_NEAR((*image)(0, 0).r, 10, 3) << name;  // BGR on disk, RGB in memory
    EXPECT_NEAR((*image)(0, 0).b, 30, 3) << name;
  }
  EXPECT_EQ(readError(write("g.png", "garbage")),
            (dir_ / "g.png").string() + ": not an image OpenCV can decode");
  EXPECT_EQ(readError(write("empty.png", "")),
            (dir_ / "empty.png").string() + ": not an image OpenCV can decode");
  EXPECT_EQ(readError((dir_ / "nope.png").string()),
            (dir_ / "nope.png").string() + ": image file not found");
}

}  // namespace
}  // namespace sonomap::perception
