// Network output -> category probabilities, and resizing back to the image without shifts.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sonomap/perception/category_segmentation.hpp"

namespace sonomap::perception {
namespace {

LabelMapping smallMapping() {
  // 4 classes: 0 other, 1 wall, 2 floor, 3 also wall (e.g. painting).
  LabelMapping m;
  m.label_set = "test";
  m.class_names = {"other", "wall", "floor", "painting"};
  m.category_of_class = {kUnknownLabel, 0, 1, 0};
  return m;
}

TEST(CategorySegmentation, SoftmaxProbabilitiesAreSummedPerCategory) {
  ClassOutput out;
  out.num_classes = 4;
  out.width_px = 2;
  out.height_px = 1;
  out.content_width_px = 2;
  out.content_height_px = 1;
  // Pixel 0 scores (0, 1, 2, 3); pixel 1 scores (5, 0, 0, 0).
  out.scores = {0, 5, 1, 0, 2, 0, 3, 0};
  out.labels = Image<std::uint16_t>(2, 1);
  auto s = categoriesAtNetworkResolution(out, smallMapping(), 1.0f);
  ASSERT_TRUE(s) << s.error().message;
  const double z0 = 1 + std::exp(1.0) + std::exp(2.0) + std::exp(3.0);
  EXPECT_NEAR(s->probability(0, 0, 0), (std::exp(1.0) + std::exp(3.0)) / z0, 1e-6);  // wall
  EXPECT_NEAR(s->probability(1, 0, 0), std::exp(2.0) / z0, 1e-6);                    // floor
  EXPECT_NEAR(s->probability(kUnknownPlane, 0, 0), 1.0 / z0, 1e-6);
  EXPECT_NEAR(s->probability(5, 0, 0), 0.0, 1e-9);
  EXPECT_EQ(s->labels(0, 0), 0);
  EXPECT_EQ(s->labels(1, 0), kUnknownLabel);  // "other" dominates pixel 1
  EXPECT_NEAR(s->confidence(1, 0), std::exp(5.0) / (std::exp(5.0) + 3), 1e-6);
  // A higher temperature flattens the distribution.
  CategoryOptions hot;
  hot.softmax_temperature = 100.0f;
  auto flat = categoriesAtNetworkResolution(out, smallMapping(), 1.0f, hot);
  ASSERT_TRUE(flat);
  EXPECT_NEAR(flat->probability(0, 0, 0), 0.5, 0.02);
}

TEST(CategorySegmentation, LabelOutputsGetTheConfiguredConfidence) {
  ClassOutput out;
  out.num_classes = 4;
  out.width_px = 3;
  out.height_px = 1;
  out.content_width_px = 3;
  out.content_height_px = 1;
  out.labels = Image<std::uint16_t>(3, 1);
  out.labels[0] = 2;
  out.labels[1] = 3;
  out.labels[2] = 0;
  CategoryOptions options;
  options.label_confidence = 0.6f;
  auto s = categoriesAtNetworkResolution(out, smallMapping(), 1.0f, options);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->labels[0], 1);
  EXPECT_EQ(s->labels[1], 0);
  EXPECT_EQ(s->labels[2], kUnknownLabel);
  EXPECT_FLOAT_EQ(s->probability(1, 0, 0), 0.6f);
  EXPECT_FLOAT_EQ(s->probability(3, 0, 0), 0.05f);
  EXPECT_FLOAT_EQ(s->confidence[1], 0.6f);
  out.labels[0] = 7;  // beyond the mapping
  EXPECT_FALSE(categoriesAtNetworkResolution(out, smallMapping(), 1.0f, options));
}

// A 640x480 label map with rectangles, down to 512x512 and back: regions keep their place.
TEST(CategorySegmentation, NearestResizeDownAndBackDoesNotShiftLabels) {
  Image<std::uint8_t> truth(640, 480, 0);
  for (int y = 100; y < 300; ++y) {
    for (int x = 200; x < 520; ++x) truth(x, y) = 1;
  }
  for (int y = 350; y < 480; ++y) {
    for (int x = 0; x < 640; ++x) truth(x, y) = 2;
  }
  const auto small = resizeLabelsNearest(truth, 640, 480, 512, 512);
  const auto back = resizeLabelsNearest(small, 512, 512, 640, 480);
  int mismatches = 0;
  double cx_truth = 0, cy_truth = 0, cx_back = 0, cy_back = 0;
  int n_truth = 0, n_back = 0;
  for (int y = 0; y < 480; ++y) {
    for (int x = 0; x < 640; ++x) {
      if (truth(x, y) != back(x, y)) {
        ++mismatches;
        // Only within a pixel of a boundary (x: 640 -> 512 drops every 5th column).
        const bool near_x = std::abs(x - 200) <= 1 || std::abs(x - 520) <= 1;
        const bool near_y =
            std::abs(y - 100) <= 1 || std::abs(y - 300) <= 1 || std::abs(y - 350) <= 1;
        EXPECT_TRUE(near_x || near_y) << x << "," << y;
      }
      if (truth(x, y) == 1) {
        cx_truth += x;
        cy_truth += y;
        ++n_truth;
      }
      if (back(x, y) == 1) {
        cx_back += x;
        cy_back += y;
        ++n_back;
      }
    }
  }
  EXPECT_LT(mismatches, 1000);  // of 307200 pixels
  // The rectangle's centroid stays put to a tenth of a pixel.
  EXPECT_NEAR(cx_back / n_back, cx_truth / n_truth, 0.1);
  EXPECT_NEAR(cy_back / n_back, cy_truth / n_truth, 0.1);
  // An integer upscale is exact: every source pixel becomes a 2x2 block.
  const auto twice = resizeLabelsNearest(small, 512, 512, 1024, 1024);
  for (int y = 0; y < 1024; y += 37) {
    for (int x = 0; x < 1024; x += 41) EXPECT_EQ(twice(x, y), small(x / 2, y / 2));
  }
}

TEST(CategorySegmentation, BilinearProbabilityResizeKeepsBoundariesInPlace) {
  // Network resolution 8x4, left half wall, right half floor; the content is the top-left 8x3
  // (letterbox); the image is 32x12. The wall/floor boundary must land at x = 16 exactly.
  CategorySegmentation net;
  net.width_px = 8;
  net.height_px = 4;
  net.probabilities.assign(kNumCategoryPlanes * 32, 0.0f);
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 8; ++x) {
      const int plane = y == 3 ? kUnknownPlane : (x < 4 ? 0 : 1);  // padding row: unknown
      net.probabilities[static_cast<std::size_t>(plane) * 32 + y * 8 + x] = 1.0f;
    }
  }
  const auto image = resizeToImage(net, 8, 3, 32, 12);
  ASSERT_EQ(image.width_px, 32);
  for (int y = 0; y < 12; ++y) {
    for (int x = 0; x < 32; ++x) {
      EXPECT_EQ(image.labels(x, y), x < 16 ? 0 : 1) << x << "," << y;
      float sum = 0;
      for (int k = 0; k < kNumCategoryPlanes; ++k) sum += image.probability(k, x, y);
      EXPECT_NEAR(sum, 1.0f, 1e-5f);
    }
  }
  EXPECT_NEAR(image.probability(0, 15, 5), 0.5f + 1.0f / 8, 1e-5f);  // 0.5 px from the edge
}

TEST(CategorySegmentation, StridedResizeSamplesWhereTheNetworksUpsamplingWould) {
  // A stride-4 output of a 16x8 input: 4x2 pixels whose wall probability rises by 0.1 per pixel
  // from 0.32 in x (floor takes the rest). The network's own final Resize ("asymmetric") would give
  // input pixel x the value at x / 4, the edge repeated past the last pixel; at the input size the
  // strided resize must reproduce exactly that.
  CategorySegmentation net;
  net.width_px = 4;
  net.height_px = 2;
  net.probabilities.assign(kNumCategoryPlanes * 8, 0.0f);
  for (int y = 0; y < 2; ++y) {
    for (int x = 0; x < 4; ++x) {
      net.probabilities[0 * 8 + y * 4 + x] = 0.32f + 0.1f * static_cast<float>(x);
      net.probabilities[1 * 8 + y * 4 + x] = 0.68f - 0.1f * static_cast<float>(x);
    }
  }
  const auto image = resizeToImage(net, 16, 8, 16, 8, 4);
  ASSERT_EQ(image.width_px, 16);
  ASSERT_EQ(image.height_px, 8);
  for (int y = 0; y < 8; ++y) {
    for (int x = 0; x < 16; ++x) {
      const float expected = 0.32f + 0.1f * std::min(static_cast<float>(x) / 4.0f, 3.0f);
      EXPECT_NEAR(image.probability(0, x, y), expected, 1e-3f) << x << "," << y;
      EXPECT_NEAR(image.probability(0, x, y) + image.probability(1, x, y), 1.0f, 1e-5f);
      EXPECT_EQ(image.labels(x, y), expected > 0.5f ? 0 : 1) << x << "," << y;
    }
  }
  // Half the size: pixel u covers input pixels 2u and 2u + 1, sampled at their middle 2u + 0.5.
  const auto half = resizeToImage(net, 16, 8, 8, 4, 4);
  EXPECT_NEAR(half.probability(0, 1, 1), 0.32f + 0.1f * 2.5f / 4.0f, 1e-3f);

  // Half-pixel outputs (Autoseg's upsampling, TFLite half_pixel_centers): output pixel x sits on
  // input pixel 4 x + 1.5, so input pixel u reads output (u + 0.5) / 4 - 0.5, clamped to the
  // edges.
  const auto centred = resizeToImage(net, 16, 8, 16, 8, 4, true);
  for (int x = 0; x < 16; ++x) {
    const float at = std::clamp((static_cast<float>(x) + 0.5f) / 4.0f - 0.5f, 0.0f, 3.0f);
    EXPECT_NEAR(centred.probability(0, x, 3), 0.32f + 0.1f * at, 1e-3f) << x;
  }
}

}  // namespace
}  // namespace sonomap::perception
