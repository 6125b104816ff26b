// Surfaces and volume against closed-form geometry: shoeboxes, tilted planes, spheres.

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "sonomap/acoustics/surface_analysis.hpp"
#include "synthetic_rooms.hpp"

namespace sonomap::acoustics {
namespace {

using test::setFree;
using test::setOccupied;

SurfaceSummary surfacesOf(const map::VoxelMap& m, const SurfaceOptions& options = {}) {
  auto grid = OccupancyGrid::build(m);
  EXPECT_TRUE(grid.ok());
  return analyzeSurfaces(*grid, options);
}

TEST(AcousticsSurfaces, ShoeboxAreaVolumeAndPerCategoryAreaAreExact) {
  test::ShoeboxSpec s;
  s.nx = 60;
  s.ny = 50;
  s.nz = 40;
  const auto m = test::makeShoebox(s);
  auto grid = OccupancyGrid::build(m);
  ASSERT_TRUE(grid.ok());
  const SurfaceSummary surf = analyzeSurfaces(*grid);
  const double r = s.resolution_m;
  const double lx = (s.nx + 1) * r, ly = (s.ny + 1) * r, lz = (s.nz + 1) * r;
  // Measured at the middle of the shell: exact up to the 8 corners (res^2 / 8 each... 6 res^2).
  EXPECT_NEAR(surf.total_area_m2, 2 * (lx * ly + ly * lz + lx * lz), 6.01 * r * r);
  EXPECT_NEAR(surf.area_by_category_m2[1], lx * ly, 1.01 * r * r);  // floor
  EXPECT_NEAR(surf.area_by_category_m2[2], lx * ly, 1.01 * r * r);  // ceiling
  EXPECT_NEAR(surf.area_by_category_m2[0], 2 * (ly * lz + lx * lz), 4.01 * r * r);
  EXPECT_DOUBLE_EQ(surf.unknown_area_m2, 0.0);
  EXPECT_EQ(surf.voxels.size(),
            static_cast<std::size_t>(2 * (s.nx * s.ny + s.ny * s.nz + s.nx * s.nz)));
  EXPECT_NEAR(surf.staircase_area_m2, 2 * (s.nx * s.ny + s.ny * s.nz + s.nx * s.nz) * r * r, 1e-9);
  for (const auto& v : surf.voxels) {
    // Normals point into the room and are exact, even next to the room's edges.
    ASSERT_NEAR(v.normal.cast<double>().cwiseAbs().maxCoeff(), 1.0, 1e-6);
  }
  const VolumeSummary vol = analyzeVolume(*grid);
  EXPECT_EQ(vol.method, VolumeMethod::kEnclosed);
  EXPECT_EQ(vol.interior_voxels, static_cast<std::size_t>(s.nx * s.ny * s.nz));
  EXPECT_NEAR(vol.observed_free_m3, s.nx * s.ny * s.nz * r * r * r, 1e-9);
  EXPECT_NEAR(vol.volume_m3, lx * ly * lz, 0.002 * lx * ly * lz);
}

TEST(AcousticsSurfaces, OpenBoxHasNoEnclosedVolumeAndFallsBackToFreeSpace) {
  test::ShoeboxSpec s;
  s.nx = s.ny = s.nz = 20;
  auto m = test::makeShoebox(s);
  setFree(m, {-1, 5, 5});  // a hole in a wall connects the room to the outside
  auto grid = OccupancyGrid::build(m);
  ASSERT_TRUE(grid.ok());
  const VolumeSummary vol = analyzeVolume(*grid);
  EXPECT_EQ(vol.method, VolumeMethod::kObservedFree);
  EXPECT_EQ(vol.interior_voxels, 0u);
  EXPECT_NEAR(vol.volume_m3, (20 * 20 * 20 + 1) * std::pow(s.resolution_m, 3), 1e-9);
}

TEST(AcousticsSurfaces, SmallClosedPocketInAnOpenRoomIsNotTheRoom) {
  test::ShoeboxSpec s;
  s.nx = s.ny = s.nz = 20;
  auto m = test::makeShoebox(s);
  setFree(m, {-1, 5, 5});  // open room
  // A solid 3x3x3 block on the floor with one free (observed) voxel sealed inside it.
  for (int z = 0; z < 3; ++z)
    for (int y = 8; y < 11; ++y)
      for (int x = 8; x < 11; ++x) setOccupied(m, {x, y, z}, 5);
  setFree(m, {9, 9, 1});
  auto grid = OccupancyGrid::build(m);
  ASSERT_TRUE(grid.ok());
  const VolumeSummary vol = analyzeVolume(*grid);
  EXPECT_EQ(vol.interior_voxels, 1u);
  EXPECT_GT(vol.enclosed_m3, 0.0);
  EXPECT_EQ(vol.method, VolumeMethod::kObservedFree);
  EXPECT_DOUBLE_EQ(vol.volume_m3, vol.observed_free_m3);
}

TEST(AcousticsSurfaces, SolidBlockInsideTheRoomIsNotRoomVolume) {
  test::ShoeboxSpec s;
  s.nx = s.ny = s.nz = 30;
  const auto room = test::makeShoebox(s);
  // Copy the room without the cabinet's inside [11, 19) x [11, 19) x [1, 9): never observed.
  map::MapOptions mo;
  mo.resolution_m = s.resolution_m;
  map::VoxelMap m(mo);
  room.forEachObserved([&](const map::VoxelView& v) {
    const auto& k = v.key;
    const bool inside = k.x >= 11 && k.x < 19 && k.y >= 11 && k.y < 19 && k.z >= 1 && k.z < 9;
    if (inside) return;
    if (room.model().occupied(v.log_odds)) {
      setOccupied(m, k, v.material());
    } else {
      setFree(m, k);
    }
  });
  // A cabinet scanned from outside: occupied shell, unknown inside (the flood fill must not count
  // it).
  for (int z = 0; z < 10; ++z)
    for (int y = 10; y < 20; ++y)
      for (int x = 10; x < 20; ++x) {
        const bool shell = z == 9 || y == 10 || y == 19 || x == 10 || x == 19 || z == 0;
        // Inside: never observed (unknown), enclosed by the occupied shell.
        if (shell) setOccupied(m, {x, y, z}, 5);
      }
  auto grid = OccupancyGrid::build(m);
  ASSERT_TRUE(grid.ok());
  const VolumeSummary vol = analyzeVolume(*grid);
  const double r3 = std::pow(s.resolution_m, 3);
  // Interior cells: 30^3 minus the 10^3 block; faces: 6*30^2 room faces, less the floor under
  // the block, plus its 5 free sides.
  EXPECT_EQ(vol.interior_voxels, static_cast<std::size_t>(27000 - 1000));
  EXPECT_EQ(vol.interior_faces, static_cast<std::size_t>(6 * 900 - 100 + 5 * 100));
  EXPECT_NEAR(vol.volume_m3, (26000 + 0.5 * 5800) * r3, 1e-9);
  const SurfaceSummary surf = analyzeSurfaces(*grid);
  // The cabinet at mid-layer: 9 x 9 voxels wide (centre to centre), 10 high above the floor's
  // mid-layer: top 9 x 9, sides 4 x 9 x 10; the convex edges keep exact normals.
  const double rr = s.resolution_m * s.resolution_m;
  EXPECT_NEAR(surf.area_by_category_m2[5], (81 + 4 * 9 * 10) * rr, 2.01 * rr);
}

// A half-space n.x <= 0, voxelized conservatively (voxels touching it occupied, the rest free),
// inside a cube of +-half voxels; the area of the surface voxels whose centres project into a
// disk of radius rho must be pi rho^2.
double planeAreaRatio(const Eigen::Vector3d& normal, double res, int half, double rho) {
  map::MapOptions o;
  o.resolution_m = res;
  map::VoxelMap m(o);
  const Eigen::Vector3d n = normal.normalized();
  const double reach = 0.5 * res * n.cwiseAbs().sum();
  for (int z = -half; z < half; ++z)
    for (int y = -half; y < half; ++y)
      for (int x = -half; x < half; ++x) {
        const Eigen::Vector3d c((x + 0.5) * res, (y + 0.5) * res, (z + 0.5) * res);
        if (n.dot(c) <= reach) {
          setOccupied(m, {x, y, z}, 0);
        } else {
          setFree(m, {x, y, z});
        }
      }
  const SurfaceSummary surf = surfacesOf(m);
  double area = 0;
  for (const auto& v : surf.voxels) {
    const Eigen::Vector3d c = m.centerOf(v.key);
    const Eigen::Vector3d q = c - n.dot(c) * n;
    if (q.norm() <= rho) area += v.area_m2;
  }
  return area / (std::numbers::pi * rho * rho);
}

TEST(AcousticsSurfaces, TiltedPlanesAboutOneAxisGiveTheirTrueArea) {
  for (double deg : {0.0, 10.0, 30.0, 45.0}) {
    const double t = deg * std::numbers::pi / 180.0;
    const Eigen::Vector3d n =
        Eigen::AngleAxisd(t, Eigen::Vector3d::UnitX()) * Eigen::Vector3d::UnitZ();
    const double ratio = planeAreaRatio(n, 0.05, 32, 1.1);
    EXPECT_NEAR(ratio, 1.0, 0.05) << deg << " deg";
    EXPECT_NEAR(ratio, 1.0, 0.02) << deg << " deg (tighter)";
  }
}

TEST(AcousticsSurfaces, TiltedPlanesAboutTwoAxesGiveTheirTrueArea) {
  for (double deg : {10.0, 30.0, 45.0}) {
    const double t = deg * std::numbers::pi / 180.0;
    const Eigen::Vector3d n =
        Eigen::AngleAxisd(t, Eigen::Vector3d::UnitY()) *
        (Eigen::AngleAxisd(t, Eigen::Vector3d::UnitX()) * Eigen::Vector3d::UnitZ());
    const double ratio = planeAreaRatio(n, 0.05, 32, 1.1);
    EXPECT_NEAR(ratio, 1.0, 0.05) << deg << " deg";
  }
}

TEST(AcousticsSurfaces, StaircaseAreaWithoutTheCorrectionIsWrongOnTiltedPlanes) {
  // The uncorrected face count would overestimate a 45 deg plane by sqrt(2): the correction
  // matters.
  const double t = std::numbers::pi / 4;
  const Eigen::Vector3d n =
      Eigen::AngleAxisd(t, Eigen::Vector3d::UnitX()) * Eigen::Vector3d::UnitZ();
  map::MapOptions o;
  o.resolution_m = 0.05;
  map::VoxelMap m(o);
  for (int z = -16; z < 16; ++z)
    for (int y = -16; y < 16; ++y)
      for (int x = -16; x < 16; ++x) {
        const Eigen::Vector3d c((x + 0.5) * 0.05, (y + 0.5) * 0.05, (z + 0.5) * 0.05);
        if (n.dot(c) <= 0) {
          setOccupied(m, {x, y, z}, 0);
        } else {
          setFree(m, {x, y, z});
        }
      }
  const SurfaceSummary surf = surfacesOf(m);
  EXPECT_NEAR(surf.staircase_area_m2 / surf.total_area_m2, std::sqrt(2.0), 0.05);
}

// A sphere of radius R (metres) voxelized conservatively as a shell; inside free ("a round room"),
// or as a solid ball with free space outside.
map::VoxelMap makeSphere(double res, double radius, bool room) {
  map::MapOptions o;
  o.resolution_m = res;
  map::VoxelMap m(o);
  const Eigen::Vector3d center(0.013, -0.021, 0.007);  // off the grid's symmetry
  const int h = static_cast<int>(std::ceil(radius / res)) + 3;
  for (int z = -h; z <= h; ++z)
    for (int y = -h; y <= h; ++y)
      for (int x = -h; x <= h; ++x) {
        const auto [near, far] = test::cubeDistanceRange(center, {x, y, z}, res);
        if (room) {
          if (near <= radius && far >= radius) {
            setOccupied(m, {x, y, z}, 0);
          } else if (far < radius) {
            setFree(m, {x, y, z});
          }
        } else if (near <= radius) {
          setOccupied(m, {x, y, z}, 0);
        } else {
          setFree(m, {x, y, z});
        }
      }
  return m;
}

TEST(AcousticsSurfaces, SphereAreaAndVolumeWithinFivePercent) {
  const double R = 1.0;
  const double area = 4 * std::numbers::pi * R * R;
  const double volume = 4.0 / 3.0 * std::numbers::pi * R * R * R;
  for (double res : {0.05, 0.025}) {
    const auto room = makeSphere(res, R, true);
    auto grid = OccupancyGrid::build(room);
    ASSERT_TRUE(grid.ok());
    const SurfaceSummary surf = analyzeSurfaces(*grid);
    EXPECT_NEAR(surf.total_area_m2 / area, 1.0, 0.05) << "round room, res " << res;
    const VolumeSummary vol = analyzeVolume(*grid);
    EXPECT_EQ(vol.method, VolumeMethod::kEnclosed);
    EXPECT_NEAR(vol.volume_m3 / volume, 1.0, 0.02) << "round room, res " << res;

    const auto ball = makeSphere(res, R, false);
    const SurfaceSummary ball_surf = surfacesOf(ball);
    EXPECT_NEAR(ball_surf.total_area_m2 / area, 1.0, 0.05) << "ball, res " << res;
  }
}

TEST(AcousticsSurfaces, EmptyMapIsAnError) {
  const map::VoxelMap m;
  const auto grid = OccupancyGrid::build(m);
  ASSERT_FALSE(grid.ok());
  EXPECT_NE(grid.error().message.find("no observed voxels"), std::string::npos);
}

TEST(AcousticsSurfaces, TooLargeBoundsAreAnError) {
  map::VoxelMap m;
  setOccupied(m, {0, 0, 0}, 0);
  setOccupied(m, {4000, 4000, 4000}, 0);
  OccupancyGridOptions o;
  o.max_voxels = 1'000'000;
  const auto grid = OccupancyGrid::build(m, o);
  ASSERT_FALSE(grid.ok());
  EXPECT_NE(grid.error().message.find("exceeds the analysis limit"), std::string::npos);
}

}  // namespace
}  // namespace sonomap::acoustics
