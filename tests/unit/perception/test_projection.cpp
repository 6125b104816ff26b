// Projection (paper eq. 1) and hole filling on synthetic clouds with exact ground truth.

#include <gtest/gtest.h>

#include <cmath>

#include "sonomap/perception/hole_filling.hpp"
#include "sonomap/perception/projection.hpp"

namespace sonomap::perception {
namespace {

PinholeIntrinsics kinect() {
  PinholeIntrinsics k;
  k.width_px = 64;
  k.height_px = 48;
  k.fx_px = 58.5;
  k.fy_px = 58.5;
  k.cx_px = 32.0;
  k.cy_px = 24.0;
  return k;
}

Rgb8 patternColor(int x, int y) {
  return Rgb8{static_cast<std::uint8_t>(x * 4), static_cast<std::uint8_t>(y * 5),
              static_cast<std::uint8_t>((x * 7 + y * 3) % 256)};
}

// An organized RGB-D frame: a slanted depth per pixel, every 7th pixel invalid (no point).
struct OrganizedFrame {
  Image<Rgb8> color;
  PointCloud cloud_S;
};
OrganizedFrame makeFrame(const PinholeIntrinsics& k) {
  OrganizedFrame f;
  f.color = Image<Rgb8>(k.width_px, k.height_px);
  for (int y = 0; y < k.height_px; ++y) {
    for (int x = 0; x < k.width_px; ++x) {
      f.color(x, y) = patternColor(x, y);
      if ((y * k.width_px + x) % 7 == 3) continue;
      const float z = 1.0f + 0.02f * x + 0.01f * y;
      f.cloud_S.points.push_back(k.backProject(static_cast<float>(x), static_cast<float>(y), z));
      f.cloud_S.colors.push_back(f.color(x, y));
      f.cloud_S.pixel_index.push_back(static_cast<std::uint32_t>(y * k.width_px + x));
    }
  }
  return f;
}

TEST(Projection, OrganizedFrameWithOwnIntrinsicsReproducesTheColorImage) {
  const PinholeIntrinsics k = kinect();
  const OrganizedFrame f = makeFrame(k);
  auto projected = projectCloud(f.cloud_S, k);
  ASSERT_TRUE(projected) << projected.error().message;
  const ProjectedImage& p = *projected;
  ASSERT_EQ(p.width(), k.width_px);
  ASSERT_EQ(p.height(), k.height_px);
  int valid = 0;
  for (int y = 0; y < k.height_px; ++y) {
    for (int x = 0; x < k.width_px; ++x) {
      const bool has_point = (y * k.width_px + x) % 7 != 3;
      ASSERT_EQ(p.state(x, y),
                static_cast<std::uint8_t>(has_point ? PixelState::kProjected : PixelState::kEmpty))
          << x << "," << y;
      if (!has_point) {
        EXPECT_EQ(p.point_of_pixel(x, y), -1);
        continue;
      }
      ++valid;
      EXPECT_EQ(p.color(x, y), f.color(x, y)) << x << "," << y;
      EXPECT_NEAR(p.depth_m(x, y), 1.0f + 0.02f * x + 0.01f * y, 1e-5f);
    }
  }
  EXPECT_EQ(valid, static_cast<int>(f.cloud_S.size()));
  // Both directions of the index map agree with the source pixel of every point.
  for (std::size_t i = 0; i < f.cloud_S.size(); ++i) {
    ASSERT_EQ(p.pixel_of_point[i], static_cast<std::int32_t>(f.cloud_S.pixel_index[i]));
    EXPECT_EQ(p.point_of_pixel[static_cast<std::size_t>(p.pixel_of_point[i])],
              static_cast<std::int32_t>(i));
  }
}

TEST(Projection, NearestPointWinsThePixel) {
  const PinholeIntrinsics k = kinect();
  PointCloud cloud;
  // Three points on the ray through pixel (10, 20), farthest first.
  for (const float z : {3.0f, 1.5f, 2.0f}) {
    cloud.points.push_back(k.backProject(10.0f, 20.0f, z));
    cloud.colors.push_back(Rgb8{static_cast<std::uint8_t>(z * 50), 0, 0});
  }
  auto p = projectCloud(cloud, k);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->point_of_pixel(10, 20), 1);
  EXPECT_FLOAT_EQ(p->depth_m(10, 20), 1.5f);
  EXPECT_EQ(p->color(10, 20), (Rgb8{75, 0, 0}));
  // Every point keeps its pixel, hidden or not.
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(p->pixel_of_point[static_cast<std::size_t>(i)], 20 * 64 + 10);
}

TEST(Projection, FocalDistanceAndImageSizeFollowEquationOne) {
  const PinholeIntrinsics k = kinect();
  ProjectionOptions options;
  options.width_px = 32;
  options.height_px = 24;
  options.focal_px = 20.0;
  PointCloud cloud;
  cloud.points = {
      {0.5f, -0.25f, 2.0f}, {0.0f, 0.0f, 1.0f}, {5.0f, 0.0f, 1.0f}, {0.0f, 0.0f, -1.0f}};
  auto p = projectCloud(cloud, k, options);
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_EQ(p->width(), 32);
  EXPECT_DOUBLE_EQ(p->intrinsics.fx_px, 20.0);
  EXPECT_DOUBLE_EQ(p->intrinsics.cx_px, k.scaled(32, 24).cx_px);
  const double cx = p->intrinsics.cx_px;
  const double cy = p->intrinsics.cy_px;
  // X' = X F / Z + cx: 0.5 * 20 / 2 = 5 px right of the center, 2.5 px up.
  const int x0 = static_cast<int>(std::floor(cx + 5.0 + 0.5));
  const int y0 = static_cast<int>(std::floor(cy - 2.5 + 0.5));
  EXPECT_EQ(p->pixel_of_point[0], y0 * 32 + x0);
  EXPECT_EQ(p->point_of_pixel(x0, y0), 0);
  EXPECT_EQ(p->pixel_of_point[2], -1);                 // 100 px right: outside
  EXPECT_EQ(p->pixel_of_point[3], -1);                 // behind the sensor
  EXPECT_EQ(p->color(x0, y0), (Rgb8{128, 128, 128}));  // no colors: grey
}

TEST(Projection, BadInputsAreErrors) {
  PinholeIntrinsics bad = kinect();
  bad.fx_px = 0.0;
  PointCloud cloud;
  cloud.points = {{0.0f, 0.0f, 1.0f}};
  EXPECT_FALSE(projectCloud(cloud, bad));
  cloud.colors = {Rgb8{}, Rgb8{}};
  auto mismatched = projectCloud(cloud, kinect());
  ASSERT_FALSE(mismatched);
  EXPECT_NE(mismatched.error().message.find("1 points but 2 colors"), std::string::npos);
  ProjectionOptions negative;
  negative.focal_px = -3.0;
  cloud.colors.clear();
  EXPECT_FALSE(projectCloud(cloud, kinect(), negative));
}

TEST(HoleFilling, SingleHoleGetsTheRoundedMeanOfItsEightNeighbours) {
  Image<Rgb8> color(5, 5);
  Image<std::uint8_t> state(5, 5, static_cast<std::uint8_t>(PixelState::kProjected));
  int sum_r = 0, sum_g = 0, sum_b = 0;
  for (int y = 0; y < 5; ++y) {
    for (int x = 0; x < 5; ++x) {
      color(x, y) = Rgb8{static_cast<std::uint8_t>(10 * x + y), static_cast<std::uint8_t>(7 * y),
                         static_cast<std::uint8_t>(x * y)};
      if (std::abs(x - 2) <= 1 && std::abs(y - 2) <= 1 && !(x == 2 && y == 2)) {
        sum_r += color(x, y).r;
        sum_g += color(x, y).g;
        sum_b += color(x, y).b;
      }
    }
  }
  color(2, 2) = Rgb8{};
  state(2, 2) = static_cast<std::uint8_t>(PixelState::kEmpty);
  EXPECT_EQ(fillHoles(color, state), 1);
  EXPECT_EQ(color(2, 2), (Rgb8{static_cast<std::uint8_t>((sum_r + 4) / 8),
                               static_cast<std::uint8_t>((sum_g + 4) / 8),
                               static_cast<std::uint8_t>((sum_b + 4) / 8)}));
  EXPECT_EQ(state(2, 2), static_cast<std::uint8_t>(PixelState::kFilled));
  EXPECT_EQ(state(1, 1), static_cast<std::uint8_t>(PixelState::kProjected));
}

TEST(HoleFilling, LargeHoleClosesRingByRingUpToTheMaximumRadius) {
  // A 21x21 uniform image with a 13x13 hole in the middle: radius 6 from the rim to the center.
  Image<Rgb8> color(21, 21, Rgb8{100, 150, 200});
  Image<std::uint8_t> state(21, 21, static_cast<std::uint8_t>(PixelState::kProjected));
  for (int y = 4; y <= 16; ++y) {
    for (int x = 4; x <= 16; ++x) {
      color(x, y) = Rgb8{};
      state(x, y) = static_cast<std::uint8_t>(PixelState::kEmpty);
    }
  }
  HoleFillOptions options;
  options.max_radius_px = 3;
  options.fill_remaining = false;  // the mean filter alone (push-pull: test_rgbd_segmentation)
  Image<Rgb8> c3 = color;
  Image<std::uint8_t> s3 = state;
  // Rings at Chebyshev distance 1..3 from the rim: 13^2 - 7^2 = 120 pixels.
  EXPECT_EQ(fillHoles(c3, s3, options), 120);
  EXPECT_EQ(s3(10, 10), static_cast<std::uint8_t>(PixelState::kEmpty));
  EXPECT_EQ(s3(6, 6), static_cast<std::uint8_t>(PixelState::kFilled));
  EXPECT_EQ(s3(7, 10), static_cast<std::uint8_t>(PixelState::kEmpty));
  EXPECT_EQ(c3(6, 6), (Rgb8{100, 150, 200}));  // mean of a uniform neighbourhood
  options.max_radius_px = 7;
  EXPECT_EQ(fillHoles(color, state, options), 169);
  EXPECT_EQ(color(10, 10), (Rgb8{100, 150, 200}));
}

TEST(HoleFilling, ProjectedFrameKeepsFilledPixelsWithoutPoints) {
  const PinholeIntrinsics k = kinect();
  const OrganizedFrame f = makeFrame(k);
  auto p = projectCloud(f.cloud_S, k);
  ASSERT_TRUE(p);
  const int empty_before =
      static_cast<int>(std::count(p->state.pixels().begin(), p->state.pixels().end(),
                                  static_cast<std::uint8_t>(PixelState::kEmpty)));
  EXPECT_EQ(fillHoles(*p), empty_before);  // isolated holes: one pass fills all
  for (std::size_t i = 0; i < p->state.size(); ++i) {
    if (p->state[i] == static_cast<std::uint8_t>(PixelState::kFilled)) {
      EXPECT_EQ(p->point_of_pixel[i], -1);
    } else {
      EXPECT_EQ(p->state[i], static_cast<std::uint8_t>(PixelState::kProjected));
    }
  }
}

}  // namespace
}  // namespace sonomap::perception
