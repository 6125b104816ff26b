// analyzeRoom end to end on synthetic shoeboxes: areas, volume and RT60 against closed forms; JSON.

#include <cmath>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "sonomap/acoustics/room_acoustics.hpp"
#include "synthetic_rooms.hpp"

namespace sonomap::acoustics {
namespace {

const MaterialDatabase& db() {
  static const auto d = MaterialDatabase::loadDefault();
  return *d;
}

TEST(AcousticsRoom, ShoeboxRt60WithinTwoPercentOfSabineAndEyring) {
  test::ShoeboxSpec s;
  s.resolution_m = 0.05;
  s.nx = 79;
  s.ny = 99;
  s.nz = 59;  // a 4 x 5 x 3 m room (surfaces through the shell voxels' centres)
  const auto m = test::makeShoebox(s);
  auto r = analyzeRoom(m, db(), MaterialAssignment::paperDefault());
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_NEAR(r->volume.volume_m3, 60.0, 0.002 * 60);
  EXPECT_NEAR(r->surface_area_m2, 94.0, 0.002 * 94);
  ASSERT_EQ(r->materials.size(), 3u);
  EXPECT_EQ(r->materials[0].name, "concrete");  // largest first
  EXPECT_NEAR(r->materials[0].area_m2, 54.0, 0.002 * 54);
  const std::vector<MaterialArea> truth = {
      {"linoleum", 20, db().find("linoleum")->analysisAbsorption()},
      {"plywood", 20, db().find("plywood")->analysisAbsorption()},
      {"concrete", 54, db().find("concrete")->analysisAbsorption()}};
  auto expected = computeReverberation(60.0, truth);
  ASSERT_TRUE(expected.ok());
  for (int b = 0; b < kNumAnalysisBands; ++b) {
    EXPECT_NEAR(r->reverberation.rt60_sabine_s[b], expected->rt60_sabine_s[b],
                0.02 * expected->rt60_sabine_s[b]);
    EXPECT_NEAR(r->reverberation.rt60_eyring_s[b], expected->rt60_eyring_s[b],
                0.02 * expected->rt60_eyring_s[b]);
  }
  // 125 Hz by hand: A = 20 * 0.02 + 20 * 0.42 + 54 * 0.01 = 9.34 m2 (+ air), T ~ 0.161 * 60 / 9.34
  // = 1.03 s.
  EXPECT_NEAR(r->reverberation.rt60_sabine_s[0], 1.03, 0.02);

  const auto j = nlohmann::json::parse(reportToJson(*r));
  for (const char* key : {"volume_m3", "surface_area_m2", "bands_hz", "rt60_sabine_s",
                          "rt60_eyring_s", "materials"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["bands_hz"].size(), 6u);
  EXPECT_EQ(j["materials"][0]["name"], "concrete");
  EXPECT_EQ(j["materials"][0]["absorption"].size(), 6u);
  EXPECT_DOUBLE_EQ(j["rt60_sabine_s"][2].get<double>(), r->reverberation.rt60_sabine_s[2]);
  EXPECT_NE(reportToText(*r).find("RT60 Sabine"), std::string::npos);
}

TEST(AcousticsRoom, UserAssignmentChangesTheResult) {
  test::ShoeboxSpec s;
  s.nx = s.ny = s.nz = 40;
  const auto m = test::makeShoebox(s);
  auto carpet = MaterialAssignment::paperDefault();
  carpet.material_names[1] = "carpet_tufted_9m";  // floor
  auto plain = analyzeRoom(m, db(), MaterialAssignment::paperDefault());
  auto carpeted = analyzeRoom(m, db(), carpet);
  ASSERT_TRUE(plain.ok() && carpeted.ok());
  EXPECT_LT(carpeted->reverberation.rt60_sabine_s[4], 0.5 * plain->reverberation.rt60_sabine_s[4]);
  carpet.material_names[1] = "nonsense";
  auto bad = analyzeRoom(m, db(), carpet);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("category 'floor' is assigned unknown material 'nonsense'"),
            std::string::npos);
}

TEST(AcousticsRoom, OwnDatabaseNeedsMaterialsOnlyForTheMapsCategories) {
  // A database with only the shoebox's three materials: the other categories' paper materials
  // are missing from it, which must not matter for a map without those categories.
  MaterialDatabase mine;
  for (const char* name : {"concrete", "linoleum", "plywood"})
    ASSERT_TRUE(mine.add(*db().find(name), "mine.json"));
  test::ShoeboxSpec s;
  s.nx = s.ny = s.nz = 20;
  auto r = analyzeRoom(test::makeShoebox(s), mine, MaterialAssignment::paperDefault());
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->materials.size(), 3u);
  s.ceiling = 3;  // a glass ceiling: window, whose thick glass the database lacks
  auto glass = analyzeRoom(test::makeShoebox(s), mine, MaterialAssignment::paperDefault());
  ASSERT_FALSE(glass.ok());
  EXPECT_NE(glass.error().message.find("category 'window' is not listed, so it keeps the paper's "
                                       "material 'thick glass'"),
            std::string::npos)
      << glass.error().message;
}

TEST(AcousticsRoom, UnknownSurfacesAbsorbLikeTheKnownOnesOrAsTold) {
  test::ShoeboxSpec s;
  s.nx = s.ny = s.nz = 40;
  s.ceiling = kUnknownLabel;
  const auto m = test::makeShoebox(s);
  auto r = analyzeRoom(m, db(), MaterialAssignment::paperDefault());
  ASSERT_TRUE(r.ok()) << r.error().message;
  const double side = 41 * 0.05;
  EXPECT_NEAR(r->unknown_area_m2, side * side, 0.002 * side * side);
  EXPECT_EQ(r->unknown_treatment, "mean of the known surfaces");
  // Mean absorption is that of the known surfaces (floor + 4 walls).
  const auto lin = db().find("linoleum")->analysisAbsorption(),
             con = db().find("concrete")->analysisAbsorption();
  EXPECT_NEAR(r->reverberation.mean_absorption[0], (lin[0] + 4 * con[0]) / 5, 0.002);
  RoomAcousticsOptions o;
  o.unknown_material = "plywood";
  auto told = analyzeRoom(m, db(), MaterialAssignment::paperDefault(), o);
  ASSERT_TRUE(told.ok());
  EXPECT_NEAR(told->reverberation.mean_absorption[0], (lin[0] + 4 * con[0] + 0.42) / 6, 0.002);
  o.unknown_material = "nonsense";
  EXPECT_FALSE(analyzeRoom(m, db(), MaterialAssignment::paperDefault(), o).ok());
}

TEST(AcousticsRoom, MapWithoutSurfacesIsAnError) {
  map::VoxelMap m;
  test::setFree(m, {0, 0, 0});
  auto r = analyzeRoom(m, db(), MaterialAssignment::paperDefault());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("no surface"), std::string::npos);
}

}  // namespace
}  // namespace sonomap::acoustics
