// Labels from the sensor's color image (segmentColorImage), the push-pull fill of large holes,
// and the CRF's 3-D position kernel.

#include <gtest/gtest.h>

#include "sonomap/perception/dense_crf.hpp"
#include "sonomap/perception/geometric_prior.hpp"
#include "sonomap/perception/hole_filling.hpp"
#include "sonomap/perception/rgbd_segmentation.hpp"

namespace sonomap::perception {
namespace {

/// A "network" whose class map is the color image's red channel (class = r / 100): known output,
/// no model file.
class RedChannelSegmenter final : public Segmenter {
 public:
  RedChannelSegmenter() {
    manifest_.name = "red";
    manifest_.output_kind = OutputKind::kLabels;
    manifest_.num_classes = 3;
  }
  Expected<ClassOutput> segment(const Image<Rgb8>& image) override {
    ++calls;
    last_size = {image.width(), image.height()};
    ClassOutput out;
    out.num_classes = 3;
    out.width_px = out.content_width_px = image.width();
    out.height_px = out.content_height_px = image.height();
    out.labels = Image<std::uint16_t>(image.width(), image.height());
    for (std::size_t i = 0; i < image.size(); ++i) {
      out.labels[i] = static_cast<std::uint16_t>(image[i].r / 100);
    }
    return out;
  }
  const ModelManifest& manifest() const override { return manifest_; }
  int calls = 0;
  std::pair<int, int> last_size;

 private:
  ModelManifest manifest_;
};

LabelMapping threeClasses() {
  LabelMapping m;
  m.label_set = "test";
  m.class_names = {"a", "b", "c"};
  m.category_of_class = {0, 5, kUnknownLabel};  // wall, furniture, unknown
  return m;
}

PinholeIntrinsics camera(int w, int h) {
  PinholeIntrinsics k;
  k.width_px = w;
  k.height_px = h;
  k.fx_px = k.fy_px = w;
  k.cx_px = (w - 1) / 2.0;
  k.cy_px = (h - 1) / 2.0;
  return k;
}

TEST(ColorImageLabels, EveryPointTakesTheLabelOfItsCameraPixel) {
  // 40x30 camera image: left half class 0 (wall), right half class 1 (furniture), a 4x4 block of
  // class 2 (unknown). Depth has a big hole on the left: the points that exist keep their
  // labels, and the hole never reaches the network as black.
  const int w = 40, h = 30;
  Image<Rgb8> color(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x)
      color(x, y) = Rgb8{static_cast<std::uint8_t>(x < 20 ? 50 : 150), 0, 0};
  }
  for (int y = 10; y < 14; ++y) {
    for (int x = 28; x < 32; ++x) color(x, y) = Rgb8{250, 0, 0};
  }
  Image<float> depth(w, h, 2.0f);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < 12; ++x) depth(x, y) = 0.0f;
  }
  const PinholeIntrinsics K = camera(w, h);
  PointCloud cloud;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (depth(x, y) == 0.0f) continue;
      cloud.points.push_back(K.backProject(static_cast<float>(x), static_cast<float>(y), 2.0f));
      cloud.pixel_index.push_back(static_cast<std::uint32_t>(y * w + x));
    }
  }
  RedChannelSegmenter net;
  CloudSegmentationOptions options;
  options.use_crf = false;
  options.projection.width_px = w;  // labels at the camera's resolution: exact borders
  options.projection.height_px = h;
  auto result = segmentColorImage(cloud, color, depth, K, net, threeClasses(), options);
  ASSERT_TRUE(result) << result.error().message;
  EXPECT_EQ(net.calls, 1);
  EXPECT_EQ(net.last_size, std::make_pair(w, h));  // the camera image itself, not a rebuilt one
  ASSERT_EQ(cloud.categories.size(), cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const int x = static_cast<int>(cloud.pixel_index[i]) % w;
    const int y = static_cast<int>(cloud.pixel_index[i]) / w;
    const bool block = x >= 28 && x < 32 && y >= 10 && y < 14;
    const std::uint8_t expected = block ? kUnknownLabel : (x < 20 ? 0 : 5);
    ASSERT_EQ(cloud.categories[i], expected) << "pixel " << x << "," << y;
    EXPECT_EQ(result->point_confidence[i] > 0.0f, !block);
  }

  // At half the size (20x15) each label pixel covers 2x2 camera pixels: points still follow.
  options.projection.width_px = 20;
  options.projection.height_px = 15;
  result = segmentColorImage(cloud, color, depth, K, net, threeClasses(), options);
  ASSERT_TRUE(result) << result.error().message;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const int x = static_cast<int>(cloud.pixel_index[i]) % w;
    if (x < 18) {
      ASSERT_EQ(cloud.categories[i], 0);
    } else if (x >= 22 && x < 26) {
      ASSERT_EQ(cloud.categories[i], 5);
    }
  }
}

TEST(ColorImageLabels, Errors) {
  RedChannelSegmenter net;
  PointCloud cloud;
  cloud.points = {{0, 0, 1}};
  Image<Rgb8> color(8, 6);
  Image<float> depth(8, 6, 1.0f);
  auto e = segmentColorImage(cloud, color, depth, camera(8, 6), net, threeClasses());
  ASSERT_FALSE(e);
  EXPECT_NE(e.error().message.find("no pixel index"), std::string::npos) << e.error().message;
  cloud.pixel_index = {0};
  e = segmentColorImage(cloud, color, Image<float>(4, 3), camera(8, 6), net, threeClasses());
  ASSERT_FALSE(e);
  EXPECT_NE(e.error().message.find("depth image is 4x3"), std::string::npos);
  e = segmentColorImage(cloud, color, depth, camera(16, 12), net, threeClasses());
  ASSERT_FALSE(e);
  EXPECT_NE(e.error().message.find("intrinsics are for 16x12"), std::string::npos);
}

TEST(HoleFilling, LargeHolesAreFilledCompletelyAndMarkedFilled) {
  // A 64x48 image with one valid 8x8 block in a corner: the mean filter (radius 8) cannot reach
  // the far side; push-pull must fill everything with that block's colors, never black.
  Image<Rgb8> color(64, 48);
  Image<std::uint8_t> state(64, 48, static_cast<std::uint8_t>(PixelState::kEmpty));
  for (int y = 0; y < 8; ++y) {
    for (int x = 0; x < 8; ++x) {
      color(x, y) = Rgb8{200, 100, 50};
      state(x, y) = static_cast<std::uint8_t>(PixelState::kProjected);
    }
  }
  HoleFillOptions partial;
  partial.fill_remaining = false;
  Image<Rgb8> c1 = color;
  Image<std::uint8_t> s1 = state;
  fillHoles(c1, s1, partial);
  EXPECT_EQ(s1(63, 47), static_cast<std::uint8_t>(PixelState::kEmpty));  // the old behaviour

  const int filled = fillHoles(color, state);
  EXPECT_EQ(filled, 64 * 48 - 64);
  for (std::size_t i = 0; i < color.size(); ++i) {
    ASSERT_NE(state[i], static_cast<std::uint8_t>(PixelState::kEmpty));
    ASSERT_EQ(color[i], (Rgb8{200, 100, 50}));
  }
  EXPECT_EQ(state(63, 47), static_cast<std::uint8_t>(PixelState::kFilled));
  EXPECT_EQ(state(0, 0), static_cast<std::uint8_t>(PixelState::kProjected));

  // Two colors: far pixels take the mean of the nearest cell that has data.
  Image<Rgb8> two(4, 1);
  Image<std::uint8_t> st(4, 1, static_cast<std::uint8_t>(PixelState::kEmpty));
  two(0, 0) = Rgb8{100, 0, 0};
  two(3, 0) = Rgb8{0, 0, 200};
  st(0, 0) = st(3, 0) = static_cast<std::uint8_t>(PixelState::kProjected);
  EXPECT_EQ(fillRemainingHoles(two, st), 2);
  EXPECT_EQ(two(1, 0), (Rgb8{100, 0, 0}));  // its 2x2 cell holds pixel 0
  EXPECT_EQ(two(2, 0), (Rgb8{0, 0, 200}));  // ... and pixel 3

  Image<Rgb8> none(4, 4);
  Image<std::uint8_t> nst(4, 4, static_cast<std::uint8_t>(PixelState::kEmpty));
  EXPECT_EQ(fillRemainingHoles(none, nst), 0);  // nothing to fill from
}

TEST(DenseCrfPosition, LabelsStopAtDepthEdges) {
  // One color everywhere; the left half at 1 m is confidently label 0, the right half at 3 m
  // weakly label 1. A strong position-only smoothness kernel floods the right half with 0; the
  // 3-D position kernel, with the same pixel width, keeps the two surfaces apart.
  const int w = 32, h = 16, labels = 2;
  const Image<Rgb8> image(w, h, Rgb8{90, 90, 90});
  std::vector<float> unary(static_cast<std::size_t>(labels) * w * h);
  std::vector<float> positions(static_cast<std::size_t>(w) * h * 3);
  const std::size_t plane = static_cast<std::size_t>(w) * h;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      const bool left = x < w / 2;
      const float p0 = left ? 0.95f : 0.45f;
      unary[i] = -std::log(p0);
      unary[plane + i] = -std::log(1.0f - p0);
      positions[i * 3] = static_cast<float>(x) * 0.01f;
      positions[i * 3 + 1] = static_cast<float>(y) * 0.01f;
      positions[i * 3 + 2] = left ? 1.0f : 3.0f;
    }
  }
  DenseCrfOptions flat;
  flat.bilateral_compat = 0.0f;
  flat.gaussian_sxy_px = 40.0f;
  flat.gaussian_compat = 10.0f;
  auto smoothed = runDenseCrf(image, unary, labels, flat);
  ASSERT_TRUE(smoothed) << smoothed.error().message;
  EXPECT_EQ(smoothed->labels(w - 1, h / 2), 0);  // flooded across the depth edge

  DenseCrfOptions depth;
  depth.bilateral_compat = 0.0f;
  depth.gaussian_compat = 0.0f;
  depth.position_weight = 10.0f;
  depth.position_sxy_px = 40.0f;
  depth.position_sxyz_m = 0.2f;
  auto kept = runDenseCrf(image, unary, labels, depth, positions);
  ASSERT_TRUE(kept) << kept.error().message;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) ASSERT_EQ(kept->labels(x, y), x < w / 2 ? 0 : 1) << x << "," << y;
  }
  // Without positions the kernel is not built: the result is the unary's arg-max.
  auto unused = runDenseCrf(image, unary, labels, depth);
  ASSERT_TRUE(unused);
  EXPECT_EQ(unused->labels(0, 0), 0);
  EXPECT_EQ(unused->labels(w - 1, 0), 1);

  auto wrong = runDenseCrf(image, unary, labels, depth, std::span<const float>(positions).first(9));
  ASSERT_FALSE(wrong);
  EXPECT_NE(wrong.error().message.find("position values"), std::string::npos);
  depth.position_sxyz_m = -1.0f;
  EXPECT_FALSE(runDenseCrf(image, unary, labels, depth, positions));
}

}  // namespace
}  // namespace sonomap::perception

namespace sonomap::perception {
namespace {

TEST(GeometricPrior, WallsVerticalFloorsHorizontal) {
  // A level camera 1 m above a floor, facing a wall 3 m away: depth per pixel from the two
  // planes. The network (probabilities below) says "ceiling" everywhere; the prior must turn the
  // wall into wall and the floor into floor, and leave a pixel without depth alone.
  const int w = 160, h = 120;
  PinholeIntrinsics K;
  K.width_px = w;
  K.height_px = h;
  K.fx_px = K.fy_px = 100.0;
  K.cx_px = 79.5;
  K.cy_px = 59.5;
  Image<float> depth(w, h, 3.0f);
  for (int y = 0; y < h; ++y) {
    const double dy = (y - K.cy_px) / K.fy_px;  // ray direction y per unit z
    if (dy > 1.0 / 3.0) {
      for (int x = 0; x < w; ++x) depth(x, y) = static_cast<float>(1.0 / dy);  // floor y = 1 m
    }
  }
  depth(5, 5) = 0.0f;
  const Image<Eigen::Vector3f> normals = depthNormals(depth, K);
  EXPECT_NEAR(normals(80, 30).z(), -1.0f, 1e-3f);   // the wall faces the camera
  EXPECT_NEAR(normals(80, 105).y(), -1.0f, 1e-3f);  // the floor faces up (-y)
  EXPECT_TRUE(normals(5, 5).isZero());              // no depth, no normal
  EXPECT_TRUE(normals(0, 10).isZero());             // the border has no neighbours

  CategorySegmentation seg;
  seg.width_px = w;
  seg.height_px = h;
  seg.probabilities.assign(static_cast<std::size_t>(kNumCategoryPlanes) * w * h, 0.0f);
  const std::size_t plane = static_cast<std::size_t>(w) * h;
  for (std::size_t i = 0; i < plane; ++i) {
    seg.probabilities[2 * plane + i] = 0.5f;  // ceiling
    seg.probabilities[0 * plane + i] = 0.3f;  // wall
    seg.probabilities[1 * plane + i] = 0.2f;  // floor
  }
  updateLabelsFromProbabilities(seg);
  const int changed = applyGeometricPrior(seg, depth, K, -Eigen::Vector3f::UnitY());
  EXPECT_GT(changed, w * h / 2);      // every pixel with a normal
  EXPECT_EQ(seg.labels(80, 30), 0);   // wall
  EXPECT_EQ(seg.labels(80, 105), 1);  // floor
  EXPECT_EQ(seg.labels(5, 5), 2);     // no depth: the network's label
  float sum = 0.0f;
  for (int k = 0; k < kNumCategoryPlanes; ++k) sum += seg.probability(k, 80, 30);
  EXPECT_NEAR(sum, 1.0f, 1e-5f);
  // A camera looking straight down (up = -z of the camera): the wall in front is now
  // "horizontal" in its frame, so ceiling/floor stay possible there and walls are penalised.
  CategorySegmentation down = seg;
  for (std::size_t i = 0; i < plane; ++i) {
    down.probabilities[2 * plane + i] = 0.5f;
    down.probabilities[0 * plane + i] = 0.3f;
    down.probabilities[1 * plane + i] = 0.2f;
  }
  applyGeometricPrior(down, depth, K, -Eigen::Vector3f::UnitZ());
  EXPECT_EQ(down.labels(80, 30), 1);  // facing "down" toward the camera: floor, not ceiling
}

}  // namespace
}  // namespace sonomap::perception
