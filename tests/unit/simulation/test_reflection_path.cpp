// Reflection paths from a microphone along a direction of arrival, in a shoebox of known walls:
// reflection points on the walls, the law of reflection, energies, and bad input.

#include <cmath>

#include <gtest/gtest.h>

#include "sonomap/simulation/reflection_path.hpp"
#include "uniform_scene.hpp"

namespace sonomap::simulation {
namespace {

// 3.0 x 4.0 x 2.5 m; walls through the shell voxels' centres: x in [-0.025, 2.975], etc.
AcousticScene box(double alpha, double scattering) {
  return test::uniformScene(test::shoebox(0.05, 59, 79, 49), alpha, scattering);
}

TEST(ReflectionPath, BouncesBetweenOpposingWallsAtTheirPlanes) {
  const AcousticScene s = box(0.2, 0.1);
  ReflectionPathOptions o;
  o.max_bounces = 2;
  const auto path = traceReflectionPath(s, {1.0, 1.5, 1.2}, directionFromAzimuthElevation(0, 0), o);
  ASSERT_TRUE(path.ok()) << path.error().message;
  ASSERT_EQ(path->size(), 3u);
  EXPECT_NEAR((*path)[0].end_W.x(), 2.975, 1e-9);
  EXPECT_NEAR((*path)[0].length_m, 1.975, 1e-9);
  EXPECT_NEAR((*path)[1].end_W.x(), -0.025, 1e-9);
  EXPECT_NEAR((*path)[1].distance_m, 1.975 + 3.0, 1e-9);
  EXPECT_NEAR((*path)[2].end_W.x(), 2.975, 1e-9);
  for (const auto& seg : *path) {
    EXPECT_TRUE(seg.reflects);
    EXPECT_NEAR(seg.end_W.y(), 1.5, 1e-9);
    EXPECT_NEAR(seg.end_W.z(), 1.2, 1e-9);
  }
  // (1 - a)(1 - s) per reflection, no air.
  EXPECT_NEAR((*path)[0].energy[2], 0.8 * 0.9, 1e-12);
  EXPECT_NEAR((*path)[2].energy[2], std::pow(0.8 * 0.9, 3), 1e-12);
}

TEST(ReflectionPath, ObliqueRayObeysTheLawOfReflection) {
  const AcousticScene s = box(0.1, 0.1);
  ReflectionPathOptions o;
  o.max_bounces = 6;
  const Eigen::Vector3d mic(1.1, 1.7, 1.3);
  const Eigen::Vector3d d = directionFromAzimuthElevation(37, -21);
  const auto path = traceReflectionPath(s, mic, d, o);
  ASSERT_TRUE(path.ok()) << path.error().message;
  ASSERT_EQ(path->size(), 7u);
  // Unfolded, a specular path in a box is a straight line through the mirrored boxes: each
  // reflection point lies on a wall plane and the segments' directions are mirror images.
  Eigen::Vector3d in = d.normalized();
  for (std::size_t i = 0; i + 1 < path->size(); ++i) {
    const auto& seg = (*path)[i];
    ASSERT_TRUE(seg.reflects);
    const Eigen::Vector3d out = ((*path)[i + 1].end_W - seg.end_W).normalized();
    const Eigen::Vector3d mirrored = in - 2.0 * in.dot(seg.normal) * seg.normal;
    EXPECT_NEAR(out.dot(mirrored), 1.0, 1e-9) << "reflection " << i;
    int axis = 0;
    seg.normal.cwiseAbs().maxCoeff(&axis);
    const double wall = seg.normal[axis] > 0 ? -0.025
                                             : (axis == 0   ? 2.975
                                                : axis == 1 ? 3.975
                                                            : 2.475);
    EXPECT_NEAR(seg.end_W[axis], wall, 1e-9) << "reflection " << i;
    in = out;
  }
  // The total length is that of the straight line in the unfolded boxes.
  double sum = 0;
  for (const auto& seg : *path) sum += seg.length_m;
  EXPECT_NEAR(path->back().distance_m, sum, 1e-9);
}

TEST(ReflectionPath, RefusesBadStartsAndDirections) {
  const AcousticScene s = box(0.1, 0.1);
  EXPECT_FALSE(traceReflectionPath(s, {9, 1, 1}, {1, 0, 0}).ok());
  const auto wall = traceReflectionPath(s, {1, 1, -0.03}, {1, 0, 0});
  ASSERT_FALSE(wall.ok());
  EXPECT_NE(wall.error().message.find("occupied"), std::string::npos);
  EXPECT_FALSE(traceReflectionPath(s, {1, 1, 1}, {0, 0, 0}).ok());
  EXPECT_FALSE(traceReflectionPath(s, {1, 1, 1}, {NAN, 0, 0}).ok());
  ReflectionPathOptions o;
  o.max_bounces = -1;
  EXPECT_FALSE(traceReflectionPath(s, {1, 1, 1}, {1, 0, 0}, o).ok());
}

}  // namespace
}  // namespace sonomap::simulation
