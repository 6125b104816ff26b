#pragma once
// Scenes for the simulation tests: every surface one material of given absorption and
// scattering (the closed forms assume that).

#include <utility>

#include <gtest/gtest.h>

#include "sonomap/simulation/acoustic_scene.hpp"
#include "synthetic_rooms.hpp"

namespace sonomap::simulation::test {

/// Every category assigned one material "uniform" of absorption `alpha` and `scattering`.
inline std::pair<acoustics::MaterialDatabase, acoustics::MaterialAssignment> uniformMaterials(
    double alpha, double scattering) {
  acoustics::MaterialDatabase db;
  acoustics::Material m;
  m.name = "uniform";
  m.absorption.fill(alpha);
  m.scattering.fill(scattering);
  EXPECT_TRUE(db.add(m, "test").ok());
  acoustics::MaterialAssignment a;
  a.material_names.fill("uniform");
  return {std::move(db), a};
}

/// The scene of `map` with uniform materials.
inline AcousticScene uniformScene(const map::VoxelMap& map, double alpha, double scattering) {
  const auto [db, a] = uniformMaterials(alpha, scattering);
  auto s = AcousticScene::build(map, db, a);
  EXPECT_TRUE(s.ok()) << s.error().message;
  return std::move(s).value();
}

/// A shoebox of nx x ny x nz air cells at `res` (sonomap::test::makeShoebox: walls through the
/// shell voxels' centres, so the room measures (n + 1) res per axis).
inline map::VoxelMap shoebox(double res, int nx, int ny, int nz) {
  sonomap::test::ShoeboxSpec s;
  s.resolution_m = res;
  s.nx = nx;
  s.ny = ny;
  s.nz = nz;
  return sonomap::test::makeShoebox(s);
}

}  // namespace sonomap::simulation::test
