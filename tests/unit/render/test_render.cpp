// Map views, cameras, legends, frame panels and PNG writing of the render module.

#include <cmath>
#include <cstdio>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "sonomap/core/category.hpp"
#include "sonomap/map/voxel_map.hpp"
#include "sonomap/render/annotate.hpp"
#include "sonomap/render/camera.hpp"
#include "sonomap/render/figures.hpp"
#include "sonomap/render/map_view.hpp"

namespace sonomap::render {
namespace {

constexpr double kRes = 0.1;

void addVoxel(map::VoxelMap& m, const map::VoxelKey& key, std::uint8_t category,
              Rgb8 color = {10, 200, 30}) {
  m.setLogOdds(key, 2.0f);
  m.addObservation(key, &color, category);
}

/// A wall of wall-category voxels in the plane y = key 0, x keys -5..5, z keys 0..9.
map::VoxelMap wallMap() {
  map::VoxelMap m(map::MapOptions{kRes, {}});
  for (int x = -5; x <= 5; ++x) {
    for (int z = 0; z < 10; ++z) addVoxel(m, {x, 0, z}, 0);
  }
  return m;
}

/// Camera on the -y side of the wall, looking at the center of voxel key (0, 0, 5).
Camera frontCamera(double distance = 3.0) {
  Camera c;
  c.target_W = Eigen::Vector3d(0.05, 0.05, 0.55);
  c.eye_W = c.target_W - Eigen::Vector3d(0.0, distance, 0.0);
  c.up_W = Eigen::Vector3d::UnitZ();
  c.width_px = 160;
  c.height_px = 120;
  c.vertical_fov_deg = 40.0;
  return c;
}

MapViewOptions flat(MapColoring mode = MapColoring::kMaterial) {
  MapViewOptions o;
  o.mode = mode;
  o.shading = false;
  return o;
}

TEST(RenderMapView, SingleWallHasItsMaterialColorAtTheCenterAndBackgroundAround) {
  const map::VoxelMap m = wallMap();
  const auto r = renderMapView(m, frontCamera(), flat());
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->image(80, 60), categoryColor(0));
  EXPECT_EQ(r->category(80, 60), 0);
  EXPECT_EQ(r->image(1, 1), (Rgb8{255, 255, 255}));
  EXPECT_EQ(r->covered(1, 1), 0);
  EXPECT_EQ(r->stats.drawn_voxels, 110u);
  EXPECT_EQ(r->stats.category_voxels[0], 110u);
  // Only the 110 faces toward the camera are drawn (plus none of the hidden inner ones).
  EXPECT_EQ(r->stats.faces, 110u);

  // The wall spans 1.1 m x 1.0 m at 3 m: its projected extent matches the pinhole model.
  const double focal = 60.0 / std::tan(20.0 * M_PI / 180.0);
  const double half_w = focal * 0.55 / 3.0;  // wall x from -0.5 to 0.6, centered at 0.05
  int covered_row = 0;
  for (int x = 0; x < 160; ++x) covered_row += r->covered(x, 60);
  EXPECT_NEAR(covered_row, 2.0 * half_w, 2.0);
}

TEST(RenderMapView, FacesCrossingTheNearPlaneAreClippedNotDropped) {
  // A floor (top faces at z = 0.1 m) and an eye 3 cm above it looking forward and down: the
  // bottom image rows see the face right under the eye, which straddles the near plane.
  map::VoxelMap m(map::MapOptions{kRes, {}});
  for (int x = -20; x <= 20; ++x) {
    for (int y = -20; y <= 20; ++y) addVoxel(m, {x, y, 0}, 1);
  }
  Camera c;
  c.eye_W = Eigen::Vector3d(0.05, 0.05, 0.13);
  c.target_W = Eigen::Vector3d(1.05, 0.05, -0.37);  // about 27 degrees down
  c.up_W = Eigen::Vector3d::UnitZ();
  c.width_px = 160;
  c.height_px = 120;
  c.vertical_fov_deg = 60.0;  // the bottom row looks about 57 degrees down
  const auto r = renderMapView(m, c, flat());
  ASSERT_TRUE(r.ok()) << r.error().message;
  for (int x = 0; x < 160; ++x) {
    for (const int y : {119, 110, 100}) {
      ASSERT_EQ(r->covered(x, y), 1) << "pixel " << x << "," << y;
      ASSERT_EQ(r->category(x, y), 1) << "pixel " << x << "," << y;
    }
  }
}

TEST(RenderMapView, ShadingScalesTheColorWithinBounds) {
  const map::VoxelMap m = wallMap();
  MapViewOptions o;  // shading on
  const auto r = renderMapView(m, frontCamera(), o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  // Face normal toward the camera: n_C = (0, 0, -1); shade = ambient + (1 - ambient) * n.L.
  const double lambert = std::max(0.0, -o.light_C.normalized().z());
  const double s = o.ambient + (1.0 - o.ambient) * lambert;
  const Rgb8 c = categoryColor(0);
  const Rgb8 p = r->image(80, 60);
  EXPECT_NEAR(p.r, c.r * s, 1.0);
  EXPECT_NEAR(p.g, c.g * s, 1.0);
  EXPECT_NEAR(p.b, c.b * s, 1.0);
}

TEST(RenderMapView, ColorModeUsesTheVoxelColor) {
  const map::VoxelMap m = wallMap();
  const auto r = renderMapView(m, frontCamera(), flat(MapColoring::kColor));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->image(80, 60), (Rgb8{10, 200, 30}));
}

TEST(RenderMapView, NearVoxelOccludesFarOne) {
  map::VoxelMap m = wallMap();
  addVoxel(m, {0, -10, 5}, static_cast<std::uint8_t>(Category::kChair));  // 1 m in front
  // Added after the wall, and also before it in a second map: the order must not matter.
  map::VoxelMap m2(map::MapOptions{kRes, {}});
  addVoxel(m2, {0, -10, 5}, static_cast<std::uint8_t>(Category::kChair));
  for (int x = -5; x <= 5; ++x) {
    for (int z = 0; z < 10; ++z) addVoxel(m2, {x, 0, z}, 0);
  }
  for (const auto* map : {&m, &m2}) {
    const auto r = renderMapView(*map, frontCamera(), flat());
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_EQ(r->image(80, 60), categoryColor(7));
    EXPECT_EQ(r->image(80 + 30, 60), categoryColor(0));  // the wall beside the chair voxel
  }
}

TEST(RenderMapView, CeilingIsHiddenByDefaultAndHeightCutWorks) {
  map::VoxelMap m(map::MapOptions{kRes, {}});
  for (int x = 0; x < 10; ++x) {
    for (int y = 0; y < 10; ++y) {
      addVoxel(m, {x, y, 0}, static_cast<std::uint8_t>(Category::kFloor));
      addVoxel(m, {x, y, 20}, static_cast<std::uint8_t>(Category::kCeiling));
    }
  }
  Camera top = orbitCamera({0.5, 0.5, 1.0}, OrbitView{-90.0, 90.0, 5.0}, 100, 100, 30.0);
  MapViewOptions o = flat();
  auto r = renderMapView(m, top, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->image(50, 50), categoryColor(1));
  EXPECT_EQ(r->stats.hidden_voxels, 100u);

  o.hide_categories.clear();
  r = renderMapView(m, top, o);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->image(50, 50), categoryColor(2));

  o.hide_above_m = 1.0;  // ceiling centers are at z = 2.05
  r = renderMapView(m, top, o);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->image(50, 50), categoryColor(1));
}

TEST(RenderMapView, UnknownMaterialIsGrey) {
  map::VoxelMap m(map::MapOptions{kRes, {}});
  m.setLogOdds({0, 0, 5}, 2.0f);  // occupied, never labelled
  const auto r = renderMapView(m, frontCamera(), flat());
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->image(80, 60), (Rgb8{128, 128, 128}));
  EXPECT_EQ(r->stats.category_voxels[kNumCategories], 1u);
}

TEST(RenderCamera, DefaultCameraFramesEveryVoxel) {
  map::VoxelMap m(map::MapOptions{0.05, {}});
  for (int x = 0; x < 120; x += 3) {
    for (int y = 0; y < 60; y += 3) {
      addVoxel(m, {x, y, 0}, 1);
      if (x % 9 == 0) addVoxel(m, {x, y, 40}, 5);
    }
  }
  for (const double az : {-60.0, 0.0, 45.0, 180.0}) {
    for (const double el : {20.0, 55.0, 90.0}) {
      const auto cam = defaultMapCamera(m, 320, 240, az, el);
      ASSERT_TRUE(cam.ok()) << cam.error().message;
      const auto frame = cameraFrame(*cam);
      ASSERT_TRUE(frame.ok());
      double min_x = 1e9, max_x = -1e9, min_y = 1e9, max_y = -1e9;
      m.forEachOccupied([&](const map::VoxelView& v) {
        for (int i = 0; i < 8; ++i) {
          const Eigen::Vector3d p =
              m.centerOf(v.key) +
              0.025 * Eigen::Vector3d((i & 1) ? 1 : -1, (i & 2) ? 1 : -1, (i & 4) ? 1 : -1);
          const auto px = frame->project(p);
          ASSERT_TRUE(px.has_value());
          min_x = std::min(min_x, px->x());
          max_x = std::max(max_x, px->x());
          min_y = std::min(min_y, px->y());
          max_y = std::max(max_y, px->y());
        }
      });
      EXPECT_GE(min_x, 0.0) << az << " " << el;
      EXPECT_LE(max_x, 320.0) << az << " " << el;
      EXPECT_GE(min_y, 0.0) << az << " " << el;
      EXPECT_LE(max_y, 240.0) << az << " " << el;
      // Not tiny: the map fills most of the image in at least one direction.
      EXPECT_TRUE(max_x - min_x > 0.6 * 320 || max_y - min_y > 0.6 * 240) << az << " " << el;
    }
  }
}

TEST(RenderCamera, BadCamerasAreClearErrors) {
  Camera c = frontCamera();
  c.eye_W = c.target_W;
  EXPECT_NE(c.validate().error().message.find("same point"), std::string::npos);
  c = frontCamera();
  c.vertical_fov_deg = 0.0;
  EXPECT_NE(c.validate().error().message.find("field of view"), std::string::npos);
  c = frontCamera();
  c.width_px = 0;
  EXPECT_NE(c.validate().error().message.find("image size"), std::string::npos);
  c = frontCamera();
  c.up_W = Eigen::Vector3d::UnitY();
  EXPECT_NE(c.validate().error().message.find("parallel"), std::string::npos);
  c = frontCamera();
  c.eye_W.x() = std::nan("");
  EXPECT_FALSE(c.validate().ok());

  const map::VoxelMap m = wallMap();
  c = frontCamera();
  c.vertical_fov_deg = 180.0;
  EXPECT_FALSE(renderMapView(m, c).ok());
  EXPECT_FALSE(defaultMapCamera(m, 0, 100).ok());
  EXPECT_FALSE(defaultMapCamera(map::VoxelMap{}, 100, 100).ok());
  MapViewOptions bad;
  bad.ambient = 2.0f;
  EXPECT_FALSE(renderMapView(m, frontCamera(), bad).ok());
}

TEST(RenderLegend, OnlyPresentCategoriesWithTheirColors) {
  std::array<std::size_t, kNumCategories + 1> counts{};
  counts[0] = 30;
  counts[4] = 10;
  counts[kNumCategories] = 10;
  const auto entries = categoryLegendEntries(counts);
  ASSERT_EQ(entries.size(), 3u);
  EXPECT_EQ(entries[0].text, "wall (concrete)  60.0%");
  EXPECT_EQ(entries[1].text, "door (wood panel)  20.0%");
  EXPECT_EQ(entries[2].category, kUnknownLabel);
  for (const bool horizontal : {false, true}) {
    LegendStyle style;
    style.horizontal = horizontal;
    const Legend legend = renderLegend(entries, style);
    ASSERT_EQ(legend.swatches.size(), 3u);
    for (std::size_t i = 0; i < 3; ++i) {
      const PixelRect& s = legend.swatches[i];
      ASSERT_LE(s.x + s.width, legend.image.width());
      ASSERT_LE(s.y + s.height, legend.image.height());
      EXPECT_EQ(legend.image(s.x + s.width / 2, s.y + s.height / 2), entries[i].color);
    }
  }
}

TEST(RenderFigure, MaterialFigureHasLegendAndCaption) {
  const map::VoxelMap m = wallMap();
  MapFigureOptions o;
  o.view = flat();
  const auto fig = renderMapFigure(m, frontCamera(), o);
  ASSERT_TRUE(fig.ok()) << fig.error().message;
  EXPECT_EQ(fig->width(), 160);
  EXPECT_GT(fig->height(), 120);  // caption bar below
}

TEST(RenderText, WrapsAtSpacesWithinTheWidth) {
  const std::string text = "Material map, 5 cm voxels, 78703 voxels shown; ceiling hidden";
  const auto lines = wrapText(text, 200, 0.6);
  ASSERT_GT(lines.size(), 1u);
  std::string joined;
  for (const auto& l : lines) {
    EXPECT_LE(textSize(l, 0.6)[0], 200) << l;
    joined += (joined.empty() ? "" : " ") + l;
  }
  EXPECT_EQ(joined, text);
  EXPECT_EQ(wrapText("short", 1000).size(), 1u);
  EXPECT_DOUBLE_EQ(textScaleFor(1280, 960), 0.6);
  EXPECT_DOUBLE_EQ(textScaleFor(100, 100), 0.35);
}

TEST(RenderFigure, LegendAvoidsTheMap) {
  // The wall fills the left part of the image: the legend must go to a right-hand corner.
  map::VoxelMap m(map::MapOptions{kRes, {}});
  for (int x = -30; x <= 0; ++x) {
    for (int z = -20; z <= 30; ++z) addVoxel(m, {x, 0, z}, 0);
  }
  MapFigureOptions o;
  o.view = flat();
  o.show_caption = false;
  Camera c = frontCamera();
  c.width_px = 640;
  c.height_px = 480;
  const auto view = renderMapView(m, c, o.view);
  ASSERT_TRUE(view.ok());
  const auto fig = renderMapFigure(m, c, o);
  ASSERT_TRUE(fig.ok());
  // Top-left is covered by the wall in the plain view and stays the wall color in the figure.
  ASSERT_EQ(view->covered(20, 20), 1);
  EXPECT_EQ((*fig)(20, 20), categoryColor(0));
  // Somewhere on the right the legend's white box was drawn over the (white) background, and its
  // wall swatch shows the wall color away from the wall.
  bool swatch_found = false;
  for (int y = 0; y < 480 && !swatch_found; ++y) {
    for (int x = 400; x < 640; ++x) {
      if (!view->covered(x, y) && (*fig)(x, y) == categoryColor(0)) {
        swatch_found = true;
        break;
      }
    }
  }
  EXPECT_TRUE(swatch_found);
}

TEST(RenderMapView, HundredThousandVoxelRoomRendersFast) {
  // An 8 x 8 x 3 m box room at 5 cm: ~90k occupied voxels, seen from the default camera.
  map::VoxelMap m(map::MapOptions{0.05, {}});
  for (int a = 0; a < 160; ++a) {
    for (int b = 0; b < 160; ++b) {
      addVoxel(m, {a, b, 0}, 1);
      addVoxel(m, {a, b, 59}, 2);
    }
    for (int z = 1; z < 59; ++z) {
      addVoxel(m, {a, 0, z}, 0);
      addVoxel(m, {a, 159, z}, 0);
      addVoxel(m, {0, a, z}, 0);
      addVoxel(m, {159, a, z}, 0);
    }
  }
  MapViewOptions o;
  o.hide_categories.clear();
  o.hide_above_m = 2.95;  // cut the ceiling (centers at 2.975 m) by height instead
  const auto cam = defaultMapCamera(m, 1280, 960, OrbitView{-60.0, 55.0, 0.0}, o);
  ASSERT_TRUE(cam.ok()) << cam.error().message;
  auto r = renderMapView(m, *cam, o);  // first call: page faults of fresh buffers
  ASSERT_TRUE(r.ok());
  r = renderMapView(m, *cam, o);
  ASSERT_TRUE(r.ok());
  EXPECT_GT(r->stats.drawn_voxels, 60000u);
  EXPECT_EQ(r->stats.hidden_voxels, 160u * 160u);
  EXPECT_GT(r->stats.covered_pixels, 1280u * 960u / 4);
  std::printf("render of %zu voxels (%zu faces) at 1280x960: %.1f ms\n", r->stats.drawn_voxels,
              r->stats.faces, r->stats.milliseconds);
  // Measured ~50 ms in Release on the 2-core VM; generous for sanitizer and debug builds.
  EXPECT_LT(r->stats.milliseconds, 2000.0);
}

TEST(RenderPng, RoundTripsThroughImread) {
  Image<Rgb8> image(7, 5);
  for (int y = 0; y < 5; ++y) {
    for (int x = 0; x < 7; ++x) {
      image(x, y) = Rgb8{static_cast<std::uint8_t>(30 * x), static_cast<std::uint8_t>(40 * y), 200};
    }
  }
  const auto dir = std::filesystem::temp_directory_path() / "sonomap_render_test";
  std::filesystem::create_directories(dir);
  const auto path = dir / "round.png";
  ASSERT_TRUE(writePng(image, path).ok());
  const cv::Mat bgr = cv::imread(path.string(), cv::IMREAD_COLOR);
  ASSERT_EQ(bgr.cols, 7);
  ASSERT_EQ(bgr.rows, 5);
  for (int y = 0; y < 5; ++y) {
    for (int x = 0; x < 7; ++x) {
      const auto p = bgr.at<cv::Vec3b>(y, x);
      EXPECT_EQ((Rgb8{p[2], p[1], p[0]}), image(x, y));
    }
  }
  EXPECT_FALSE(writePng(Image<Rgb8>{}, dir / "empty.png").ok());
  const Status s = writePng(image, dir / "no" / "such" / "dir.png");
  EXPECT_FALSE(s.ok());
  std::filesystem::remove_all(dir);
}

TEST(RenderFramePanels, PanelsSideBySideWithLegend) {
  perception::ProjectedImage image;
  image.color = Image<Rgb8>(320, 240, {90, 90, 90});
  perception::CategorySegmentation before;
  before.labels = Image<std::uint8_t>(320, 240, kUnknownLabel);
  for (int x = 0; x < 160; ++x) before.labels(x, 10) = 0;
  perception::CategorySegmentation after;
  after.labels = Image<std::uint8_t>(160, 120, 1);  // half size: resized
  for (int x = 0; x < 80; ++x) after.labels(x, 100) = 7;
  const auto fig = renderFramePanels(image, &before, after);
  ASSERT_TRUE(fig.ok()) << fig.error().message;
  // Three panels with 8 px gaps; the legend wraps to the panels' width.
  EXPECT_EQ(fig->width(), 3 * 320 + 2 * 8);
  EXPECT_GT(fig->height(), 240);
  // The last panel is the resized CRF output: floor, with the chair row at y = 200..201.
  const int y0 = fig->height() - 1;  // below everything: white legend margin
  EXPECT_EQ((*fig)(fig->width() - 1, y0), (Rgb8{255, 255, 255}));
  bool floor_found = false;
  bool chair_found = false;
  for (int y = 0; y < fig->height(); ++y) {
    floor_found |= (*fig)(2 * 328 + 200, y) == categoryColor(1);
    chair_found |= (*fig)(2 * 328 + 20, y) == categoryColor(7);
  }
  EXPECT_TRUE(floor_found);
  EXPECT_TRUE(chair_found);
  const auto two = renderFramePanels(image, nullptr, after);
  ASSERT_TRUE(two.ok());
  EXPECT_EQ(two->width(), 2 * 320 + 8);
  perception::CategorySegmentation empty;
  EXPECT_FALSE(renderFramePanels(image, nullptr, empty).ok());
}

TEST(RenderUpAxis, FromTheFloorPlane) {
  map::VoxelMap m(map::MapOptions{kRes, {}});
  for (int x = 0; x < 10; ++x) {
    for (int z = 0; z < 10; ++z) {
      addVoxel(m, {x, 20, z}, static_cast<std::uint8_t>(Category::kFloor));  // floor at y = 2.05
      addVoxel(m, {x, 0, z}, 0);                                             // stuff above: -y
    }
  }
  const auto up = estimateUpAxis(m);
  ASSERT_TRUE(up.has_value());
  EXPECT_NEAR(up->y(), -1.0, 1e-6);
  EXPECT_FALSE(estimateUpAxis(wallMap()).has_value());
}

}  // namespace
}  // namespace sonomap::render
