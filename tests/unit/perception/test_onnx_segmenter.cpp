// The ONNX backend on the real networks in ../shared/models: every model labels a real 7-Scenes
// kitchen frame plausibly, scores and labels files agree, and bad models give clear errors.

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "sonomap/perception/category_segmentation.hpp"
#include "sonomap/perception/label_image.hpp"
#include "sonomap/perception/label_mapping.hpp"
#include "sonomap/perception/model_manifest.hpp"
#include "sonomap/perception/segmenter.hpp"
#include "support/shared_data.hpp"

namespace sonomap::perception {
namespace {

namespace fs = std::filesystem;

std::array<double, kNumCategories + 1> fractions(const Image<std::uint8_t>& labels) {
  std::array<double, kNumCategories + 1> f{};
  for (std::size_t i = 0; i < labels.size(); ++i) {
    f[labels[i] < kNumCategories ? labels[i] : kNumCategories] += 1.0;
  }
  for (auto& v : f) v /= static_cast<double>(labels.size());
  return f;
}

double agreement(const Image<std::uint16_t>& a, const Image<std::uint16_t>& b) {
  std::size_t same = 0;
  for (std::size_t i = 0; i < a.size(); ++i) same += a[i] == b[i];
  return static_cast<double>(same) / static_cast<double>(a.size());
}

// Network-resolution class maps of the scores models, for the labels models to compare with.
std::map<std::string, Image<std::uint16_t>>& rawLabels() {
  static std::map<std::string, Image<std::uint16_t>> cache;
  return cache;
}

class KitchenFrame : public ::testing::TestWithParam<const char*> {};

// Measured (frame 0, stretch to the input size): MOSAIC wall 11% floor 18% furniture 60% window
// 5% chair 6%; ade32 wall 38-42% floor 17% furniture 26-31%; ade150 wall 38-40% floor 14%
// furniture 27-29% unknown 5%. Bounds leave room for another OpenCV build.
TEST_P(KitchenFrame, ModelLabelsWallFloorAndFurnitureAsMainCategories) {
  SONOMAP_REQUIRE_SHARED(image_path, "data/7scenes-redkitchen/frame-000000.color.jpg");
  SONOMAP_REQUIRE_SHARED(models_dir, "models");
  const std::string name = GetParam();
  auto info = resolveModel(name, {models_dir});
  ASSERT_TRUE(info) << info.error().message;
  auto segmenter = createOnnxSegmenter(*info);
  ASSERT_TRUE(segmenter) << segmenter.error().message;
  auto mapping = loadLabelMappingFor(info->manifest.label_set, info->manifest.num_classes);
  ASSERT_TRUE(mapping) << mapping.error().message;
  auto image = readColorImage(image_path);
  ASSERT_TRUE(image) << image.error().message;
  auto raw = (*segmenter)->segment(*image);
  ASSERT_TRUE(raw) << raw.error().message;
  EXPECT_EQ(raw->width_px, info->manifest.input_width_px);
  EXPECT_EQ(raw->num_classes, info->manifest.num_classes);
  EXPECT_EQ(raw->scores.empty(), info->manifest.output_kind == OutputKind::kLabels);
  auto seg = categoriesFromOutput(*raw, *mapping, info->manifest.softmax_temperature, 640, 480);
  ASSERT_TRUE(seg) << seg.error().message;
  ASSERT_EQ(seg->labels.width(), 640);
  ASSERT_EQ(seg->labels.height(), 480);

  const auto f = fractions(seg->labels);
  std::string text;
  for (int k = 0; k <= kNumCategories; ++k) {
    text += fmt::format(" {} {:.3f}", categoryName(k < kNumCategories ? k : 255), f[k]);
  }
  std::printf("%s:%s\n", name.c_str(), text.c_str());
  EXPECT_GT(f[0], 0.05) << text;  // wall
  EXPECT_GT(f[1], 0.08) << text;  // floor
  EXPECT_GT(f[5], 0.15) << text;  // furniture
  EXPECT_GT(f[0] + f[1] + f[5], 0.70) << text;
  EXPECT_LT(f[2], 0.02) << text;  // the camera looks down: no ceiling
  EXPECT_LT(f[kNumCategories], 0.15) << text;

  // argmax(scores) == labels (MODELS.md: 100% of pixels on its samples).
  const std::string base = name.substr(0, name.rfind('_'));
  if (info->manifest.output_kind == OutputKind::kScores) {
    rawLabels()[base] = raw->labels;
  } else if (const auto it = rawLabels().find(base); it != rawLabels().end()) {
    EXPECT_GT(agreement(it->second, raw->labels), 0.995) << base;
  }
}

INSTANTIATE_TEST_SUITE_P(SharedModels, KitchenFrame,
                         ::testing::Values("mosaic_r3_scores", "mosaic_r3_labels",
                                           "deeplabv3_mnv2_ade32_scores",
                                           "deeplabv3_mnv2_ade32_labels",
                                           "deeplabv3_mnv2_ade150_scores",
                                           "deeplabv3_mnv2_ade150_labels"));

// Ten ADE20K validation images through MOSAIC labels; expectations from looking at them: 1 an
// armchair, 3 portable toilets (doors) before a stone wall, 5 a room with chairs, 6 and 7 outdoor
// scenes (nothing acoustic), 8 a room with furniture, 10 a bed. Measured: chair 63%; wall 66% door
// 16%; floor 36% chair 29%; unknown 100% and 100%; furniture 57%; furniture 90%.
TEST(OnnxSegmenter, Ade20kSamplesGetTheirObviousCategories) {
  SONOMAP_REQUIRE_SHARED(samples, "models/samples");
  auto info = resolveModel("mosaic_r3_labels");
  ASSERT_TRUE(info) << info.error().message;
  auto segmenter = createOnnxSegmenter(*info);
  ASSERT_TRUE(segmenter) << segmenter.error().message;
  auto mapping = loadLabelMappingFor("ade20k", 32);
  ASSERT_TRUE(mapping);
  struct Expectation {
    int sample;
    int plane;
    double min_fraction;
  };
  const std::vector<Expectation> expectations = {
      {1, 7, 0.45}, {3, 0, 0.5},  {3, 4, 0.08}, {5, 1, 0.2},  {5, 7, 0.15},
      {6, 8, 0.95}, {7, 8, 0.95}, {8, 5, 0.4},  {10, 5, 0.7},
  };
  std::map<int, std::array<double, kNumCategories + 1>> measured;
  for (const auto& e : expectations) {
    if (measured.count(e.sample) == 0) {
      const fs::path path = samples / fmt::format("ADE_val_{:08d}.jpg", e.sample);
      auto image = readColorImage(path);
      ASSERT_TRUE(image) << image.error().message;
      auto seg = segmentCategories(**segmenter, *image, *mapping);
      ASSERT_TRUE(seg) << seg.error().message;
      measured[e.sample] = fractions(seg->labels);
    }
    EXPECT_GT(measured[e.sample][static_cast<std::size_t>(e.plane)], e.min_fraction)
        << "sample " << e.sample << " category plane " << e.plane;
  }
}

// mosaic_r3_s4_scores runs mosaic_r3_scores.onnx only up to the tensor before its final 4x
// upsampling: its raw scores are the 512x512 ones at every 4th pixel (bit for bit: the
// upsampling's "asymmetric" samples hit the grid), and its categories at the frame's size agree
// with the full graph's nearly everywhere (they differ where interpolating probabilities rather
// than scores moves a boundary; measured 99.89 % of 640x480 pixels, scores max difference 0).
TEST(OnnxSegmenter, StrideFourScoresAreTheFullGraphsBeforeItsUpsampling) {
  SONOMAP_REQUIRE_SHARED(image_path, "data/7scenes-redkitchen/frame-000000.color.jpg");
  SONOMAP_REQUIRE_SHARED(models_dir, "models");
  auto image = readColorImage(image_path);
  ASSERT_TRUE(image) << image.error().message;
  auto full_info = resolveModel("mosaic_r3_scores", {models_dir});
  auto strided_info = resolveModel("mosaic_r3_s4_scores", {models_dir});
  ASSERT_TRUE(full_info && strided_info);
  EXPECT_EQ(strided_info->model_path, full_info->model_path);
  EXPECT_EQ(strided_info->manifest.output_stride, 4);
  auto full = createOnnxSegmenter(*full_info);
  auto strided = createOnnxSegmenter(*strided_info);
  ASSERT_TRUE(full && strided);
  auto full_out = (*full)->segment(*image);
  auto strided_out = (*strided)->segment(*image);
  ASSERT_TRUE(full_out && strided_out);
  ASSERT_EQ(strided_out->width_px, 128);
  ASSERT_EQ(strided_out->height_px, 128);
  EXPECT_EQ(strided_out->stride, 4);
  EXPECT_EQ(strided_out->content_width_px, 512);
  const std::size_t full_plane = 512 * 512;
  const std::size_t plane = 128 * 128;
  double max_diff = 0.0;
  for (int c = 0; c < 32; ++c) {
    for (int y = 0; y < 128; ++y) {
      for (int x = 0; x < 128; ++x) {
        const float a = strided_out->scores[c * plane + static_cast<std::size_t>(y) * 128 + x];
        const float b = full_out->scores[c * full_plane + static_cast<std::size_t>(4 * y) * 512 +
                                         static_cast<std::size_t>(4 * x)];
        max_diff = std::max(max_diff, static_cast<double>(std::abs(a - b)));
      }
    }
  }
  EXPECT_LT(max_diff, 1e-4);
  auto mapping = loadLabelMappingFor("ade20k", 32);
  ASSERT_TRUE(mapping);
  auto a = categoriesFromOutput(*full_out, *mapping, 1.0f, 640, 480);
  auto b = categoriesFromOutput(*strided_out, *mapping, 1.0f, 640, 480);
  ASSERT_TRUE(a && b);
  std::size_t same = 0;
  for (std::size_t i = 0; i < a->labels.size(); ++i) same += a->labels[i] == b->labels[i];
  const double agree = static_cast<double>(same) / static_cast<double>(a->labels.size());
  std::printf("stride 4 vs full graph: scores max diff %.3g, categories agree on %.2f %%\n",
              max_diff, 100.0 * agree);
  EXPECT_GT(agree, 0.995);
}

// Writes a manifest for `model_file` with the given input size and class count into `dir`.
fs::path writeManifest(const fs::path& dir, const std::string& name, const fs::path& model_file,
                       int size, int classes, const std::string& kind,
                       const std::string& input_name = "input_nhwc") {
  const fs::path path = dir / (name + ".json");
  std::ofstream(path) << fmt::format(
      R"({{"name": "{}", "file": "{}", "input": {{"name": "{}", "width": {}, "height": {}}},
          "output": {{"kind": "{}", "num_classes": {}, "label_set": "ade20k"}}}})",
      name, model_file.string(), input_name, size, size, kind, classes);
  return path;
}

class BadModels : public ::testing::Test {
 protected:
  void SetUp() override {
    // One folder per test and process: ctest -j runs the tests of this fixture side by side.
    dir_ = fs::temp_directory_path() /
           ("sonomap_bad_models_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(BadModels, MissingFileIsAnError) {
  ModelInfo info;
  info.manifest.name = "ghost";
  info.manifest.file = "ghost.onnx";
  auto none = createOnnxSegmenter(info);
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message.find("\"ghost.onnx\" was not found"), std::string::npos);
  info.model_path = dir_ / "ghost.onnx";
  auto missing = createOnnxSegmenter(info);
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("ghost.onnx: model file not found"), std::string::npos);
}

TEST_F(BadModels, CorruptOnnxBytesAreAnError) {
  const fs::path model = dir_ / "corrupt.onnx";
  {
    std::ofstream out(model, std::ios::binary);
    for (int i = 0; i < 4096; ++i) out.put(static_cast<char>((i * 131 + 7) % 256));
  }
  auto info = resolveModel(writeManifest(dir_, "corrupt", model, 512, 32, "scores").string());
  ASSERT_TRUE(info) << info.error().message;
  auto segmenter = createOnnxSegmenter(*info);
  ASSERT_FALSE(segmenter);
  EXPECT_NE(segmenter.error().message.find(model.string()), std::string::npos);
  EXPECT_NE(segmenter.error().message.find("corrupt or unsupported ONNX"), std::string::npos)
      << segmenter.error().message;
  // A truncated copy of a real model, too.
  SONOMAP_REQUIRE_SHARED(real, "models/mosaic_r3_labels.onnx");
  const fs::path truncated = dir_ / "truncated.onnx";
  {
    std::ifstream in(real, std::ios::binary);
    std::vector<char> bytes(100000);
    in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    std::ofstream(truncated, std::ios::binary).write(bytes.data(), in.gcount());
  }
  info = resolveModel(writeManifest(dir_, "truncated", truncated, 512, 32, "labels").string());
  ASSERT_TRUE(info);
  auto cut = createOnnxSegmenter(*info);
  EXPECT_FALSE(cut);
}

TEST_F(BadModels, ManifestThatDoesNotMatchTheModelIsAnError) {
  SONOMAP_REQUIRE_SHARED(scores, "models/mosaic_r3_scores.onnx");
  SONOMAP_REQUIRE_SHARED(labels, "models/mosaic_r3_labels.onnx");
  OnnxSegmenterOptions validate;
  validate.validate_on_load = true;
  struct Case {
    fs::path manifest;
    std::string expected;
  };
  std::vector<Case> cases = {
      {writeManifest(dir_, "wrong_classes", scores, 512, 151, "scores"),
       "is not the [1,151,H,W] scores"},
      {writeManifest(dir_, "wrong_kind", scores, 512, 32, "labels"),
       "is not the [1,H,W] label map"},
      {writeManifest(dir_, "wrong_size", labels, 256, 32, "labels"),
       "inference failed for input \"input_nhwc\" [1,256,256,3]"},
      {writeManifest(dir_, "wrong_input", labels, 512, 32, "labels", "image"),
       "inference failed for input \"image\""},
  };
  {
    // An output tensor the graph does not have, and a stride the graph's output does not have.
    const fs::path path = dir_ / "wrong_tensor.json";
    std::ofstream(path) << fmt::format(
        R"({{"name": "wrong_tensor", "file": "{}", "input": {{"width": 512, "height": 512}},
            "output": {{"name": "t9999", "num_classes": 32, "label_set": "ade20k"}}}})",
        scores.string());
    const fs::path strided = dir_ / "wrong_stride.json";
    std::ofstream(strided) << fmt::format(
        R"({{"name": "wrong_stride", "file": "{}", "input": {{"width": 512, "height": 512}},
            "output": {{"num_classes": 32, "label_set": "ade20k", "stride": 4}}}})",
        scores.string());
    cases.push_back({path, "names output \"t9999\", which is no tensor of the model"});
    cases.push_back({strided,
                     "output is 512x512 but the manifest's input is 512x512 with output "
                     "stride 4"});
  }
  for (const auto& c : cases) {
    auto info = resolveModel(c.manifest.string());
    ASSERT_TRUE(info) << info.error().message;
    auto segmenter = createOnnxSegmenter(*info, validate);
    ASSERT_FALSE(segmenter) << c.manifest;
    EXPECT_NE(segmenter.error().message.find(c.expected), std::string::npos)
        << segmenter.error().message;
    EXPECT_NE(segmenter.error().message.find(c.manifest.string()), std::string::npos);
  }
}

}  // namespace
}  // namespace sonomap::perception
