// Model ensembles (`--model a+b`): the mean of the members' softmax probabilities on the finest
// member's grid, checked on synthetic outputs with known values and on the real networks.

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sonomap/perception/ensemble_segmenter.hpp"
#include "sonomap/perception/label_image.hpp"
#include "sonomap/perception/model_manifest.hpp"
#include "support/shared_data.hpp"

namespace sonomap::perception {
namespace {

/// Two-class scores whose class-0 probability is p[i] at pixel i (softmax of (logit(p), 0)).
ClassOutput twoClassOutput(int width, int height, int stride, const std::vector<float>& p) {
  ClassOutput o;
  o.num_classes = 2;
  o.width_px = width;
  o.height_px = height;
  o.stride = stride;
  o.content_width_px = width * stride;
  o.content_height_px = height * stride;
  o.scores.assign(2 * p.size(), 0.0f);
  for (std::size_t i = 0; i < p.size(); ++i) o.scores[i] = std::log(p[i] / (1.0f - p[i]));
  o.labels = Image<std::uint16_t>(width, height);
  return o;
}

float classZeroProbability(const ClassOutput& o, std::size_t i) {
  const std::size_t plane = static_cast<std::size_t>(o.width_px) * o.height_px;
  const float a = std::exp(o.scores[i]);
  const float b = std::exp(o.scores[plane + i]);
  return a / (a + b);
}

TEST(EnsembleSegmenter, SameGridAveragesTheProbabilities) {
  const ClassOutput a = twoClassOutput(2, 1, 4, {0.9f, 0.2f});
  const ClassOutput b = twoClassOutput(2, 1, 4, {0.3f, 0.4f});
  auto mean = averageClassProbabilities({a, b}, {1.0f, 1.0f});
  ASSERT_TRUE(mean) << mean.error().message;
  EXPECT_EQ(mean->stride, 4);
  EXPECT_NEAR(classZeroProbability(*mean, 0), 0.6f, 1e-5f);
  EXPECT_NEAR(classZeroProbability(*mean, 1), 0.3f, 1e-5f);
  EXPECT_EQ(mean->labels[0], 0);
  EXPECT_EQ(mean->labels[1], 1);
  // The scores are log-probabilities: each pixel's exp sums to 1.
  EXPECT_NEAR(std::exp(mean->scores[0]) + std::exp(mean->scores[2]), 1.0f, 1e-5f);
  // A temperature flattens that member before the mean: logit(0.9) / 2 gives p = 0.75.
  auto warm = averageClassProbabilities({a, a}, {2.0f, 1.0f});
  ASSERT_TRUE(warm);
  EXPECT_NEAR(classZeroProbability(*warm, 0), (0.75f + 0.9f) / 2.0f, 1e-5f);
}

TEST(EnsembleSegmenter, CoarserMemberIsSampledWhereTheFinerGridSits) {
  // A: stride 2, 4x1 (input pixels 0, 2, 4, 6). B: stride 4, 2x1 (input pixels 0 and 4),
  // asymmetric: A's pixel x reads B at 2x / 4 = x / 2, i.e. B0, (B0+B1)/2, B1, B1 (edge).
  const ClassOutput a = twoClassOutput(4, 1, 2, {0.5f, 0.5f, 0.5f, 0.5f});
  ClassOutput b = twoClassOutput(2, 1, 4, {0.1f, 0.7f});
  b.content_height_px = a.content_height_px;  // both cover an 8x2-pixel input
  auto mean = averageClassProbabilities({b, a}, {1.0f, 1.0f});
  ASSERT_TRUE(mean) << mean.error().message;
  EXPECT_EQ(mean->width_px, 4);
  EXPECT_EQ(mean->stride, 2);
  const float expected[4] = {0.1f, 0.4f, 0.7f, 0.7f};
  for (int x = 0; x < 4; ++x) {
    EXPECT_NEAR(classZeroProbability(*mean, x), (0.5f + expected[x]) / 2.0f, 1e-5f) << x;
  }
  // Half-pixel members: A's pixel x sits on input 2x + 0.5, B reads (2x + 1) / 4 - 0.5.
  ClassOutput ha = a;
  ClassOutput hb = b;
  ha.half_pixel = hb.half_pixel = true;
  auto centred = averageClassProbabilities({ha, hb}, {1.0f, 1.0f});
  ASSERT_TRUE(centred);
  EXPECT_TRUE(centred->half_pixel);
  EXPECT_NEAR(classZeroProbability(*centred, 2), (0.5f + 0.1f + 0.6f * 0.75f) / 2.0f, 1e-5f);
}

TEST(EnsembleSegmenter, MismatchedOutputsAreErrors) {
  const ClassOutput a = twoClassOutput(2, 1, 4, {0.9f, 0.2f});
  ClassOutput three = a;
  three.num_classes = 3;
  auto e = averageClassProbabilities({a, three}, {1.0f, 1.0f});
  ASSERT_FALSE(e);
  EXPECT_NE(e.error().message.find("output 1 has 3 classes, output 0 has 2"), std::string::npos)
      << e.error().message;
  ClassOutput labels_only = a;
  labels_only.scores.clear();
  EXPECT_FALSE(averageClassProbabilities({a, labels_only}, {1.0f, 1.0f}));
  ClassOutput other_content = a;
  other_content.content_width_px = 4;
  EXPECT_FALSE(averageClassProbabilities({a, other_content}, {1.0f, 1.0f}));
}

TEST(EnsembleSegmenter, ManifestOfTheRepoModels) {
  // The repo's manifests alone (model files are not needed to combine them).
  auto by_name = [](const std::string& name) {
    for (auto& m : findModels()) {
      if (m.manifest.name == name) return m;
    }
    ADD_FAILURE() << name << " not in data/models";
    return ModelInfo{};
  };
  auto info = ensembleModelInfo({by_name("mosaic_r3_scores"), by_name("autoseg_xs_s8_scores")});
  ASSERT_TRUE(info) << info.error().message;
  EXPECT_EQ(info->manifest.name, "mosaic_r3_scores+autoseg_xs_s8_scores");
  EXPECT_EQ(info->manifest.output_stride, 1);  // the finest member's grid
  EXPECT_EQ(info->manifest.softmax_temperature, 1.0f);
  EXPECT_EQ(info->members.size(), 2u);
  auto other_input =
      ensembleModelInfo({by_name("mosaic_r3_scores"), by_name("deeplabv3_mnv2_ade150_scores")});
  ASSERT_FALSE(other_input);
  EXPECT_NE(other_input.error().message.find("deeplabv3_mnv2_ade150_scores"), std::string::npos)
      << other_input.error().message;
  auto labels = ensembleModelInfo({by_name("mosaic_r3_scores"), by_name("mosaic_r3_labels")});
  ASSERT_FALSE(labels);
  EXPECT_NE(labels.error().message.find("outputs labels"), std::string::npos);
  EXPECT_FALSE(ensembleModelInfo({by_name("mosaic_r3_scores")}));
  auto empty = resolveModel("mosaic_r3_scores+");
  ASSERT_FALSE(empty);
  EXPECT_NE(empty.error().message.find("an empty ensemble member"), std::string::npos);
  // The first member that fails is reported (whether or not the models are installed).
  auto unknown = resolveModel("no_such_model+mosaic_r3_scores");
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().message.find("unknown model \"no_such_model\""), std::string::npos);
}

TEST(EnsembleSegmenter, ANetworkWithItselfGivesItsOwnLabels) {
  SONOMAP_REQUIRE_SHARED(image_path, "data/7scenes-redkitchen/frame-000000.color.jpg");
  SONOMAP_REQUIRE_SHARED(models_dir, "models");
  auto image = readColorImage(image_path);
  ASSERT_TRUE(image) << image.error().message;
  auto single_info = resolveModel("mosaic_r3_s4_scores", {models_dir});
  auto pair_info = resolveModel("mosaic_r3_s4_scores+mosaic_r3_s4_scores", {models_dir});
  ASSERT_TRUE(single_info && pair_info);
  auto single = createOnnxSegmenter(*single_info);
  auto pair = createOnnxSegmenter(*pair_info);
  ASSERT_TRUE(single && pair) << (pair ? "" : pair.error().message);
  EXPECT_EQ((*pair)->manifest().name, "mosaic_r3_s4_scores+mosaic_r3_s4_scores");
  auto one = (*single)->segment(*image);
  auto two = (*pair)->segment(*image);
  ASSERT_TRUE(one && two);
  ASSERT_EQ(two->width_px, one->width_px);
  ASSERT_EQ(two->stride, 4);
  std::size_t same = 0;
  for (std::size_t i = 0; i < one->labels.size(); ++i) same += one->labels[i] == two->labels[i];
  // Only exact ties between two classes could differ.
  EXPECT_GE(static_cast<double>(same) / static_cast<double>(one->labels.size()), 0.9999);
}

}  // namespace
}  // namespace sonomap::perception
