// The simulation's validation on shoeboxes with known answers (issue 14, item 4): image-source
// delays equal the analytic images, energy is conserved without absorption, reciprocity, T30
// against Eyring, diffuse-field mean free path 4V/S; determinism and bad positions.

#include <algorithm>
#include <cmath>
#include <map>

#include <gtest/gtest.h>

#include "sonomap/simulation/simulation.hpp"
#include "uniform_scene.hpp"

namespace sonomap::simulation {
namespace {

// The shell voxels' centres are the walls: x in [-res/2, (nx + 1/2) res], etc.
struct Box {
  double res = 0.05;
  int nx = 59, ny = 79, nz = 49;  // 3.0 x 4.0 x 2.5 m
  [[nodiscard]] Eigen::Vector3d lo() const { return Eigen::Vector3d::Constant(-0.5 * res); }
  [[nodiscard]] Eigen::Vector3d size() const {
    return Eigen::Vector3d(nx + 1, ny + 1, nz + 1) * res;
  }
  [[nodiscard]] double volume() const { return size().prod(); }
  [[nodiscard]] double area() const {
    const Eigen::Vector3d s = size();
    return 2 * (s.x() * s.y() + s.y() * s.z() + s.x() * s.z());
  }
};

AcousticScene scene(const Box& b, double alpha, double scattering) {
  return test::uniformScene(test::shoebox(b.res, b.nx, b.ny, b.nz), alpha, scattering);
}

double eyring_s(const Box& b, double alpha, double c) {
  return 24.0 * std::log(10.0) * b.volume() / (c * -b.area() * std::log(1.0 - alpha));
}

TEST(SimulationShoebox, FindsTheSixWallsAsPlanes) {
  const Box b;
  const AcousticScene s = scene(b, 0.1, 0.1);
  ASSERT_EQ(s.planes().size(), 6u);
  for (const ScenePlane& p : s.planes()) {
    int axis = 0;
    p.normal.cwiseAbs().maxCoeff(&axis);
    EXPECT_NEAR(std::abs(p.normal[axis]), 1.0, 1e-9);
    const double wall = p.normal[axis] > 0 ? b.lo()[axis] : b.lo()[axis] + b.size()[axis];
    EXPECT_NEAR(p.offset_m, p.normal[axis] * wall, 1e-9);
  }
}

TEST(SimulationShoebox, ImageSourceDelaysAndOrdersEqualTheAnalyticImages) {
  const Box b;
  const AcousticScene s = scene(b, 0.2, 0.1);
  const Eigen::Vector3d src(1.07, 1.23, 1.31), rcv(2.11, 3.07, 0.93);
  ImageSourceOptions o;
  o.max_order = 3;
  o.speed_of_sound_m_s = 343.0;
  const auto paths = findSpecularPaths(s, src, rcv, o);
  // Allen & Berkley: per axis, image 2 m L + x (|2m| reflections) or 2 m L - x (|2m - 1|),
  // coordinates from the wall at lo.
  std::multimap<int, double> expected;  // order -> distance
  for (int mx = -2; mx <= 2; ++mx)
    for (int qx = 0; qx < 2; ++qx)
      for (int my = -2; my <= 2; ++my)
        for (int qy = 0; qy < 2; ++qy)
          for (int mz = -2; mz <= 2; ++mz)
            for (int qz = 0; qz < 2; ++qz) {
              const int m[3] = {mx, my, mz}, q[3] = {qx, qy, qz};
              int order = 0;
              Eigen::Vector3d image;
              for (int a = 0; a < 3; ++a) {
                const double x = src[a] - b.lo()[a];
                image[a] = b.lo()[a] + 2.0 * m[a] * b.size()[a] + (q[a] ? -x : x);
                order += std::abs(2 * m[a] - q[a]);
              }
              if (order <= 3) expected.emplace(order, (image - rcv).norm());
            }
  ASSERT_EQ(expected.size(), 63u);  // 1 + 6 + 18 + 38
  for (const auto& [order, d] : expected) {
    bool found = false;
    for (const auto& p : paths) found = found || std::abs(p.distance_m - d) < 1e-6;
    EXPECT_TRUE(found) << "no path of order " << order << " and length " << d << " m";
  }
  ASSERT_EQ(paths.size(), expected.size());
  for (int order = 0; order <= 3; ++order) {
    std::vector<double> want, got;
    for (auto [it, end] = expected.equal_range(order); it != end; ++it) want.push_back(it->second);
    for (const SpecularPath& p : paths)
      if (p.order == order) got.push_back(p.distance_m);
    std::sort(want.begin(), want.end());
    std::sort(got.begin(), got.end());
    ASSERT_EQ(got.size(), want.size()) << "order " << order;
    for (std::size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], want[i], 1e-9);
  }
  for (const SpecularPath& p : paths) {
    EXPECT_NEAR(p.delay_s, p.distance_m / 343.0, 1e-12);
    EXPECT_NEAR((p.image_source - rcv).normalized().dot(p.arrival_direction), 1.0, 1e-9);
    // Energy: (1 - a)(1 - s) per reflection and spherical spreading.
    const double want = std::pow(0.8 * 0.9, p.order) / (4 * M_PI * p.distance_m * p.distance_m);
    EXPECT_NEAR(p.energy[3] / want, 1.0, 1e-9);
  }
}

TEST(SimulationShoebox, EnergyIsConservedWithoutAbsorption) {
  const Box b;
  const AcousticScene s = scene(b, 0.0, 0.5);
  RayTracingOptions o;
  o.rays = 20000;
  o.duration_s = 0.6;
  o.bin_s = 0.01;
  o.receiver_radius_m = 0.5;
  o.threads = 2;
  const auto r = traceRays(s, {1.0, 1.5, 1.2}, {{2.0, 2.5, 1.3}}, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->stats.escaped_rays, 0u);
  const auto level = [&](std::size_t from, std::size_t to) {
    double sum = 0;
    for (std::size_t bin = from; bin < to; ++bin) sum += r->receivers[0].at(bin, 2);
    return sum / static_cast<double>(to - from);
  };
  // No decay: the energy stays in the room.
  EXPECT_NEAR(level(40, 60) / level(20, 40), 1.0, 0.02);
  // Its level: unit energy spread over the air the rays fly through (the box of the voxel faces,
  // V_air), for the share of the time they spend there (free path 4 V_air / S_air of the 4 V / S
  // the half voxels make it): c dt S / (S_air V) per bin.
  const Eigen::Vector3d air = b.size() - Eigen::Vector3d::Constant(b.res);
  const double air_area = 2 * (air.x() * air.y() + air.y() * air.z() + air.x() * air.z());
  const double want = 343.0 * o.bin_s * b.area() / (air_area * b.volume());
  EXPECT_NEAR(level(20, 60) / want, 1.0, 0.02);
}

TEST(SimulationShoebox, T30WithinTenPercentOfEyringForUniformAbsorption) {
  const Box b;
  for (const double alpha : {0.1, 0.2, 0.3}) {
    const AcousticScene s = scene(b, alpha, 0.5);
    SimulationOptions o;
    o.air_absorption = false;
    o.speed_of_sound_m_s = 343.0;
    o.rays.rays = 20000;
    o.rays.duration_s = 1.5;
    o.rays.threads = 2;
    o.impulse_responses = false;
    const auto r = simulate(s, {{1.0, 1.5, 1.2}}, {{2.1, 2.9, 1.1}}, o);
    ASSERT_TRUE(r.ok()) << r.error().message;
    const double want = eyring_s(b, alpha, 343.0);
    for (int band = 0; band < kNumAnalysisBands; ++band)
      EXPECT_NEAR(r->pairs[0].parameters[band].t30_s / want, 1.0, 0.10)
          << "alpha " << alpha << " band " << band;
  }
}

TEST(SimulationShoebox, DiffuseFieldHasMeanFreePath4VOverSAndSabineDecay) {
  const Box b;
  const double alpha = 0.05;
  const AcousticScene s = scene(b, alpha, 1.0);
  SimulationOptions o;
  o.air_absorption = false;
  o.speed_of_sound_m_s = 343.0;
  o.rays.rays = 20000;
  o.rays.duration_s = 3.0;
  o.rays.threads = 2;
  o.impulse_responses = false;
  const auto r = simulate(s, {{1.0, 1.5, 1.2}}, {{2.1, 2.9, 1.1}}, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_NEAR(r->ray_tracing[0].mean_free_path_m / (4 * b.volume() / b.area()), 1.0, 0.02);
  // Sabine: the decay rate c S a / (4 V) of a diffuse field (at a = 0.05 Eyring is 2.5 % lower).
  const double sabine = 24.0 * std::log(10.0) * b.volume() / (343.0 * b.area() * alpha);
  EXPECT_NEAR(r->pairs[0].parameters[2].t30_s / sabine, 1.0, 0.05);
}

TEST(SimulationShoebox, SwappingSourceAndReceiverGivesTheSameDecay) {
  const Box b;
  const AcousticScene s = scene(b, 0.15, 0.3);
  SimulationOptions o;
  o.rays.rays = 20000;
  o.rays.duration_s = 1.5;
  o.rays.threads = 2;
  o.impulse_responses = false;
  const Eigen::Vector3d p(0.8, 1.1, 1.4), q(2.3, 3.2, 0.9);
  const auto ab = simulate(s, {p}, {q}, o);
  const auto ba = simulate(s, {q}, {p}, o);
  ASSERT_TRUE(ab.ok() && ba.ok());
  for (int band = 0; band < kNumAnalysisBands; ++band) {
    const auto& x = ab->pairs[0].parameters[band];
    const auto& y = ba->pairs[0].parameters[band];
    EXPECT_NEAR(x.t30_s / y.t30_s, 1.0, 0.05) << band;
    EXPECT_NEAR(x.edt_s / y.edt_s, 1.0, 0.10) << band;
    EXPECT_NEAR(x.c80_db, y.c80_db, 1.0) << band;
  }
  // The specular part is exactly reciprocal.
  ASSERT_EQ(ab->pairs[0].early.size(), ba->pairs[0].early.size());
  for (std::size_t i = 0; i < ab->pairs[0].early.size(); ++i)
    EXPECT_NEAR(ab->pairs[0].early[i].delay_s, ba->pairs[0].early[i].delay_s, 1e-12);
}

TEST(SimulationShoebox, SameSeedSameResultWhateverTheThreadCount) {
  const Box b{0.1, 29, 39, 24};
  const AcousticScene s = scene(b, 0.2, 0.3);
  RayTracingOptions o;
  o.rays = 5000;
  o.rays_per_chunk = 512;
  o.duration_s = 0.5;
  o.threads = 1;
  const auto one = traceRays(s, {1.0, 1.5, 1.2}, {{2.0, 2.5, 1.3}}, o);
  o.threads = 2;
  const auto two = traceRays(s, {1.0, 1.5, 1.2}, {{2.0, 2.5, 1.3}}, o);
  o.seed = 2;
  const auto other = traceRays(s, {1.0, 1.5, 1.2}, {{2.0, 2.5, 1.3}}, o);
  ASSERT_TRUE(one.ok() && two.ok() && other.ok());
  EXPECT_EQ(one->receivers[0].energy, two->receivers[0].energy);
  EXPECT_EQ(one->stats.reflections, two->stats.reflections);
  EXPECT_NE(one->receivers[0].energy, other->receivers[0].energy);
}

TEST(SimulationShoebox, RefusesPositionsOutsideTheRoomOrInAWall) {
  const Box b{0.1, 29, 39, 24};
  const AcousticScene s = scene(b, 0.2, 0.3);
  SimulationOptions o;
  o.rays.rays = 100;
  const auto outside = simulate(s, {{10.0, 1.0, 1.0}}, {{1.0, 1.0, 1.0}}, o);
  ASSERT_FALSE(outside.ok());
  EXPECT_NE(outside.error().message.find("source 0 (10, 1, 1) is outside the map"),
            std::string::npos)
      << outside.error().message;
  const auto wall = simulate(s, {{1.0, 1.0, 1.0}}, {{1.0, 1.0, -0.05}}, o);
  ASSERT_FALSE(wall.ok());
  EXPECT_NE(wall.error().message.find("receiver 0"), std::string::npos);
  EXPECT_NE(wall.error().message.find("occupied"), std::string::npos);
}

}  // namespace
}  // namespace sonomap::simulation
