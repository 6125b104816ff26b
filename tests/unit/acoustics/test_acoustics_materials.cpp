// The material database against its source tables, the assignment file, and bad input.

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "sonomap/acoustics/material_database.hpp"
#include "support/shared_data.hpp"

namespace sonomap::acoustics {
namespace {

std::string readAll(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(AcousticsMaterials, DefaultDatabaseLoadsWithThePapersEightMaterials) {
  auto db = MaterialDatabase::loadDefault();
  ASSERT_TRUE(db.ok()) << db.error().message;
  EXPECT_GE(db->materials().size(), 100u);
  EXPECT_EQ(db->scatteringEntries().size(), 7u);
  for (auto name : kCategoryDefaultMaterial) {
    const Material* m = db->find(name);
    ASSERT_NE(m, nullptr) << name;
    EXPECT_FALSE(m->note.empty()) << name << ": the choice of source row must be documented";
    EXPECT_FALSE(db->sourceCitation(m->source).empty()) << name;
    for (int b = 1; b <= 6; ++b) EXPECT_TRUE(m->hasAbsorption(b));
  }
  for (const Material& m : db->materials())
    EXPECT_FALSE(db->sourceCitation(m.source).empty()) << m.name;
  // Spot values (Vorlaender's smooth unpainted concrete, Resonance Audio's GlassThick).
  EXPECT_DOUBLE_EQ(db->find("concrete")->absorption[1], 0.01);
  EXPECT_DOUBLE_EQ(db->find("thick glass")->absorption[0], 0.35);
  EXPECT_DOUBLE_EQ(db->find("thick glass")->absorption[7], 0.08);
  EXPECT_TRUE(std::isnan(db->find("linoleum")->absorption[7]));
}

TEST(AcousticsMaterials, EveryRowEqualsItsSourceTable) {
  SONOMAP_REQUIRE_SHARED(dir, "acoustics");
  auto db = MaterialDatabase::loadDefault();
  ASSERT_TRUE(db.ok()) << db.error().message;
  // Vorlaender 2008 (pyroomacoustics): bands 125..8000, some rows stop at 4 kHz.
  const auto v = nlohmann::json::parse(readAll(dir / "vorlaender2008_materials.json"));
  std::map<std::string, std::vector<double>> vorlaender, vorlaender_scattering;
  for (const auto& [cat, rows] : v["absorption"].items())
    for (const auto& [name, row] : rows.items())
      vorlaender[name] = row["coeffs"].get<std::vector<double>>();
  for (const auto& [cat, rows] : v["scattering"].items())
    for (const auto& [name, row] : rows.items())
      vorlaender_scattering[name] = row["coeffs"].get<std::vector<double>>();
  ASSERT_EQ(v["center_freqs"].get<std::vector<int>>(),
            (std::vector<int>{125, 250, 500, 1000, 2000, 4000, 8000}));
  // Resonance Audio: 31.25, 62.5, 125 .. 8000.
  std::map<std::string, std::vector<double>> resonance;
  std::istringstream csv(readAll(dir / "resonance_audio_materials.csv"));
  std::string line;
  while (std::getline(csv, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("material,", 0) == 0) continue;
    std::istringstream ls(line);
    std::string name, cell;
    std::getline(ls, name, ',');
    std::vector<double> values;
    while (std::getline(ls, cell, ',')) values.push_back(std::stod(cell));
    ASSERT_EQ(values.size(), 9u) << line;
    resonance[name] = values;
  }
  ASSERT_EQ(resonance.size(), 24u);

  std::size_t checked_v = 0, checked_r = 0;
  for (const Material& m : db->materials()) {
    if (m.source == "vorlaender2008") {
      ASSERT_TRUE(vorlaender.count(m.source_entry)) << m.name << " -> " << m.source_entry;
      const auto& src = vorlaender[m.source_entry];
      EXPECT_TRUE(std::isnan(m.absorption[0])) << m.name;
      for (int b = 1; b < kNumOctaveBands; ++b) {
        if (static_cast<std::size_t>(b - 1) < src.size()) {
          EXPECT_DOUBLE_EQ(m.absorption[b], src[b - 1]) << m.name << " band " << b;
        } else {
          EXPECT_TRUE(std::isnan(m.absorption[b])) << m.name << " band " << b;
        }
      }
      ++checked_v;
    } else if (m.source == "resonance_audio") {
      ASSERT_TRUE(resonance.count(m.source_entry)) << m.name << " -> " << m.source_entry;
      const auto& src = resonance[m.source_entry];
      for (int b = 0; b < kNumOctaveBands; ++b)
        EXPECT_DOUBLE_EQ(m.absorption[b], src[b + 1]) << m.name << " band " << b;
      ++checked_r;
    } else {
      ADD_FAILURE() << m.name << ": unknown source " << m.source;
    }
  }
  // Every source row is in the database (plus the 8 paper names that alias rows).
  EXPECT_EQ(checked_v + checked_r, vorlaender.size() + resonance.size() + kNumCategories);
  for (const Material& s : db->scatteringEntries()) {
    ASSERT_TRUE(vorlaender_scattering.count(s.source_entry)) << s.name;
    const auto& src = vorlaender_scattering[s.source_entry];
    for (std::size_t b = 0; b < src.size(); ++b)
      EXPECT_DOUBLE_EQ(s.scattering[b + 1], src[b]) << s.name;
  }
}

TEST(AcousticsMaterials, DefaultAssignmentFileIsThePapersTable) {
  auto db = MaterialDatabase::loadDefault();
  ASSERT_TRUE(db.ok());
  auto a = MaterialAssignment::load(defaultAssignmentPath(), *db);
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_EQ(a->material_names, MaterialAssignment::paperDefault().material_names);
  EXPECT_TRUE(a->validate(*db, "x").ok());
}

TEST(AcousticsMaterials, UserAssignmentOverridesSomeCategories) {
  auto db = MaterialDatabase::loadDefault();
  ASSERT_TRUE(db.ok());
  auto a = MaterialAssignment::parse(
      R"({"categories": {"wall": "brickwork", "chair": "chairs_wooden"}})", "mine.json", *db);
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_EQ(a->material_names[0], "brickwork");
  EXPECT_EQ(a->material_names[7], "chairs_wooden");
  EXPECT_EQ(a->material_names[1], "linoleum");
}

TEST(AcousticsMaterials, BadAssignmentsNameTheFileLineAndProblem) {
  auto db = MaterialDatabase::loadDefault();
  ASSERT_TRUE(db.ok());
  auto unknown = MaterialAssignment::parse("{\"categories\": {\n  \"wall\": \"unobtanium\"\n}}",
                                           "a.json", *db);
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.error().message,
            "a.json: line 2: category 'wall': unknown material 'unobtanium' (not in the material "
            "database)");
  auto category =
      MaterialAssignment::parse("{\"categories\": {\"sofa\": \"concrete\"}}", "a.json", *db);
  ASSERT_FALSE(category.ok());
  EXPECT_NE(category.error().message.find("category 'sofa': unknown category"), std::string::npos);
  auto syntax = MaterialAssignment::parse("{\n\"categories\": {\n\"wall\": \"concrete\",,\n}}",
                                          "a.json", *db);
  ASSERT_FALSE(syntax.ok());
  EXPECT_NE(syntax.error().message.find("a.json: line 3: invalid JSON"), std::string::npos)
      << syntax.error().message;
  auto missing = MaterialAssignment::load("/nonexistent/assign.json", *db);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().message, "/nonexistent/assign.json: cannot open the file");
}

TEST(AcousticsMaterials, PartialAssignmentIsCheckedOnTheCategoriesInUse) {
  // Your own database without the paper's materials, and an assignment listing only some
  // categories: the others keep the paper's material, fine until a map or mesh has them.
  const std::string row = "[null, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, null]";
  auto db = MaterialDatabase::parse("{\"materials\": [{\"name\": \"a\", \"absorption\": " + row +
                                        "}, {\"name\": \"b\", \"absorption\": " + row + "}]}",
                                    "mine.json");
  ASSERT_TRUE(db.ok()) << db.error().message;
  auto a = MaterialAssignment::parse(R"({"categories": {"wall": "a", "floor": "b"}})",
                                     "partial.json", *db);
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_TRUE(a->listed[0] && a->listed[1] && !a->listed[3]);
  std::array<bool, kNumCategories> used{};
  used[0] = used[1] = true;
  EXPECT_TRUE(a->checkUsedCategories(*db, used, "partial.json", "mine.json", "room.smap"));
  used[3] = true;  // window
  const Status s = a->checkUsedCategories(*db, used, "partial.json", "mine.json", "room.smap");
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message,
            "partial.json: category 'window' is not listed, so it keeps the paper's material "
            "'thick glass', which is not in mine.json (room.smap has window surfaces); list "
            "\"window\" with a material of mine.json in partial.json");
}

TEST(AcousticsMaterials, BadDatabasesAreRejectedWithTheRowAndLine) {
  const std::string head =
      "{\"bands_hz\": [63, 125, 250, 500, 1000, 2000, 4000, 8000],\n\"materials\": [\n";
  auto ok = MaterialDatabase::parse(
      head + "{\"name\": \"a\", \"absorption\": [null, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, null]}]}",
      "db.json");
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  EXPECT_DOUBLE_EQ(ok->find("a")->analysisAbsorption()[5], 0.6);

  auto above_one = MaterialDatabase::parse(
      head + "{\"name\": \"a\", \"absorption\": [null, 0.1, 1.2, 0.3, 0.4, 0.5, 0.6, null]}]}",
      "db.json");
  ASSERT_FALSE(above_one.ok());
  EXPECT_EQ(
      above_one.error().message,
      "db.json: materials 'a': line 3: \"absorption\": value 3 at 250 Hz is 1.2, outside [0, 1]");
  auto missing_band = MaterialDatabase::parse(
      head + "{\"name\": \"a\", \"absorption\": [null, 0.1, null, 0.3, 0.4, 0.5, 0.6, null]}]}",
      "db.json");
  ASSERT_FALSE(missing_band.ok());
  EXPECT_NE(missing_band.error().message.find("no absorption at 250 Hz"), std::string::npos)
      << missing_band.error().message;
  auto short_row =
      MaterialDatabase::parse(head + "{\"name\": \"a\", \"absorption\": [0.1, 0.2]}]}", "db.json");
  ASSERT_FALSE(short_row.ok());
  EXPECT_NE(short_row.error().message.find("expected an array of 8 values"), std::string::npos);
  auto duplicate = MaterialDatabase::parse(
      head +
          "{\"name\": \"a\", \"absorption\": [null, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, null]},\n"
          "{\"name\": \"a\", \"absorption\": [null, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, null]}]}",
      "db.json");
  ASSERT_FALSE(duplicate.ok());
  EXPECT_NE(duplicate.error().message.find("duplicate material name 'a'"), std::string::npos);
  auto text = MaterialDatabase::parse(
      head + "{\"name\": \"a\", \"absorption\": [null, \"x\", 0.2, 0.3, 0.4, 0.5, 0.6, null]}]}",
      "db.json");
  ASSERT_FALSE(text.ok());
  EXPECT_NE(text.error().message.find("value 2 is not a number"), std::string::npos);
  auto truncated = MaterialDatabase::parse(head + "{\"name\": \"a\", \"absor", "db.json");
  ASSERT_FALSE(truncated.ok());
  EXPECT_NE(truncated.error().message.find("db.json: line 3: invalid JSON"), std::string::npos)
      << truncated.error().message;
  auto bands = MaterialDatabase::parse("{\"bands_hz\": [125, 250],\"materials\": []}", "db.json");
  ASSERT_FALSE(bands.ok());
  EXPECT_NE(bands.error().message.find("\"bands_hz\" must be"), std::string::npos);
  auto empty = MaterialDatabase::parse("{\"materials\": []}", "db.json");
  ASSERT_FALSE(empty.ok());
  auto nofile = MaterialDatabase::load("/nonexistent/db.json");
  ASSERT_FALSE(nofile.ok());
  EXPECT_EQ(nofile.error().message, "/nonexistent/db.json: cannot open the file");
}

TEST(AcousticsMaterials, NormalizedNamesMatchAcrossSpellings) {
  EXPECT_EQ(normalizedMaterialName("Thick_Glass"), "thickglass");
  EXPECT_EQ(normalizedMaterialName("thick glass"), "thickglass");
  EXPECT_EQ(normalizedMaterialName("wood-panel"), "woodpanel");
}

}  // namespace
}  // namespace sonomap::acoustics
