#include "sonomap/acoustics/material_database.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "json_text.hpp"
#include "sonomap/core/data_dir.hpp"

namespace sonomap::acoustics {

using nlohmann::json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Reads a per-band array: numbers in [0, 1] or null, exactly kNumOctaveBands entries.
Expected<std::array<double, kNumOctaveBands>> readBands(const json& value,
                                                        const std::string& where) {
  std::array<double, kNumOctaveBands> out;
  out.fill(kNaN);
  if (!value.is_array() || value.size() != kNumOctaveBands) {
    return makeError("{}: expected an array of {} values (63 Hz - 8 kHz, null where unknown)",
                     where, kNumOctaveBands);
  }
  for (int i = 0; i < kNumOctaveBands; ++i) {
    const json& v = value[i];
    if (v.is_null()) continue;
    if (!v.is_number()) return makeError("{}: value {} is not a number", where, i + 1);
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < 0.0 || x > 1.0) {
      return makeError("{}: value {} at {} Hz is {}, outside [0, 1]", where, i + 1,
                       kOctaveBands_hz[i], x);
    }
    out[i] = x;
  }
  return out;
}

Expected<std::string> readString(const json& object, const char* key, const std::string& where,
                                 bool required) {
  const auto it = object.find(key);
  if (it == object.end()) {
    if (required) return makeError("{}: missing \"{}\"", where, key);
    return std::string();
  }
  if (!it->is_string()) return makeError("{}: \"{}\" is not a string", where, key);
  return it->get<std::string>();
}

// Parses one row of "materials" or "scattering"; `coefficients_key` says which array it carries.
Expected<Material> readRow(const json& row, std::string_view text, const std::string& what,
                           std::size_t index, const char* section) {
  std::string where = fmt::format("{}: {}[{}]", what, section, index);
  if (!row.is_object()) return makeError("{}: not an object", where);
  auto name = readString(row, "name", where, true);
  if (!name) return name.error();
  where = fmt::format("{}: {} '{}'{}", what, section, *name, lineSuffix(text, "\"" + *name + "\""));
  Material m;
  m.name = *name;
  m.absorption.fill(kNaN);
  m.scattering.fill(kNaN);
  for (auto [key, field] :
       {std::pair{"description", &m.description}, std::pair{"source", &m.source},
        std::pair{"source_entry", &m.source_entry}, std::pair{"note", &m.note}}) {
    auto s = readString(row, key, where, false);
    if (!s) return s.error();
    *field = std::move(*s);
  }
  if (m.name.empty()) return makeError("{}: empty name", where);
  for (auto [key, field] :
       {std::pair{"absorption", &m.absorption}, std::pair{"scattering", &m.scattering}}) {
    const auto it = row.find(key);
    if (it == row.end()) continue;
    auto bands = readBands(*it, where + ": \"" + key + "\"");
    if (!bands) return bands.error();
    *field = *bands;
  }
  return m;
}

}  // namespace

Expected<MaterialDatabase> MaterialDatabase::load(const std::filesystem::path& path) {
  auto text = readTextFile(path);
  if (!text) return text.error();
  return parse(*text, path.string());
}

Expected<MaterialDatabase> MaterialDatabase::loadDefault() { return load(defaultMaterialsPath()); }

Expected<MaterialDatabase> MaterialDatabase::parse(std::string_view text, const std::string& what) {
  auto parsed = parseJson(text, what);
  if (!parsed) return parsed.error();
  const json& root = *parsed;
  if (!root.is_object()) return makeError("{}: line 1: expected a JSON object", what);
  if (const auto it = root.find("bands_hz"); it != root.end()) {
    std::vector<double> bands;
    if (it->is_array()) {
      for (const auto& b : *it) bands.push_back(b.is_number() ? b.get<double>() : -1.0);
    }
    if (!std::equal(bands.begin(), bands.end(), kOctaveBands_hz.begin(), kOctaveBands_hz.end())) {
      return makeError("{}{}: \"bands_hz\" must be [63, 125, 250, 500, 1000, 2000, 4000, 8000]",
                       what, lineSuffix(text, "\"bands_hz\""));
    }
  }
  MaterialDatabase db;
  if (const auto it = root.find("sources"); it != root.end() && it->is_object()) {
    for (const auto& [key, value] : it->items()) {
      db.sources_.emplace_back(key, value.is_string() ? value.get<std::string>() : std::string());
    }
  }
  const auto materials = root.find("materials");
  if (materials == root.end() || !materials->is_array()) {
    return makeError("{}: missing the \"materials\" array", what);
  }
  for (std::size_t i = 0; i < materials->size(); ++i) {
    auto m = readRow((*materials)[i], text, what, i, "materials");
    if (!m) return m.error();
    const std::string where =
        fmt::format("{}: materials '{}'{}", what, m->name, lineSuffix(text, "\"" + m->name + "\""));
    if (Status s = db.add(std::move(*m), where); !s) return s.error();
  }
  if (const auto it = root.find("scattering"); it != root.end()) {
    if (!it->is_array()) return makeError("{}: \"scattering\" is not an array", what);
    for (std::size_t i = 0; i < it->size(); ++i) {
      auto m = readRow((*it)[i], text, what, i, "scattering");
      if (!m) return m.error();
      db.scattering_.push_back(std::move(*m));
    }
  }
  if (db.materials_.empty()) return makeError("{}: the \"materials\" array is empty", what);
  return db;
}

Status MaterialDatabase::add(Material material, const std::string& what) {
  if (material.name.empty()) return makeError("{}: empty material name", what);
  if (find(material.name))
    return makeError("{}: duplicate material name '{}'", what, material.name);
  for (int b = kFirstAnalysisBand; b < kFirstAnalysisBand + kNumAnalysisBands; ++b) {
    if (!material.hasAbsorption(b)) {
      return makeError("{}: no absorption at {} Hz (125 Hz - 4 kHz are required)", what,
                       kOctaveBands_hz[b]);
    }
  }
  for (int b = 0; b < kNumOctaveBands; ++b) {
    for (double x : {material.absorption[b], material.scattering[b]}) {
      if (!std::isnan(x) && !(x >= 0.0 && x <= 1.0)) {
        return makeError("{}: coefficient {} at {} Hz is outside [0, 1]", what, x,
                         kOctaveBands_hz[b]);
      }
    }
  }
  materials_.push_back(std::move(material));
  return {};
}

const Material* MaterialDatabase::find(std::string_view name) const {
  for (const auto& m : materials_) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

std::string MaterialDatabase::sourceCitation(std::string_view source) const {
  for (const auto& [key, text] : sources_) {
    if (key == source) return text;
  }
  return {};
}

MaterialAssignment MaterialAssignment::paperDefault() {
  MaterialAssignment a;
  for (int c = 0; c < kNumCategories; ++c)
    a.material_names[c] = std::string(kCategoryDefaultMaterial[c]);
  return a;
}

Expected<MaterialAssignment> MaterialAssignment::load(const std::filesystem::path& path,
                                                      const MaterialDatabase& database) {
  auto text = readTextFile(path);
  if (!text) return text.error();
  return parse(*text, path.string(), database);
}

Expected<MaterialAssignment> MaterialAssignment::parse(std::string_view text,
                                                       const std::string& what,
                                                       const MaterialDatabase& database) {
  auto parsed = parseJson(text, what);
  if (!parsed) return parsed.error();
  const json& root = *parsed;
  const auto categories = root.is_object() ? root.find("categories") : root.end();
  if (!root.is_object() || categories == root.end() || !categories->is_object()) {
    return makeError("{}: expected {{\"categories\": {{\"wall\": \"concrete\", ...}}}}", what);
  }
  MaterialAssignment a = paperDefault();
  for (const auto& [key, value] : categories->items()) {
    const std::string where =
        fmt::format("{}{}: category '{}'", what, lineSuffix(text, "\"" + key + "\""), key);
    const auto category = categoryFromName(key);
    if (!category || *category >= kNumCategories) {
      return makeError(
          "{}: unknown category (expected one of wall, floor, ceiling, window, door, furniture, "
          "electronics, chair)",
          where);
    }
    if (!value.is_string()) return makeError("{}: the material must be a string", where);
    const std::string name = value.get<std::string>();
    if (!database.find(name))
      return makeError("{}: unknown material '{}' (not in the material database)", where, name);
    a.material_names[*category] = name;
    a.listed[*category] = true;
  }
  return a;
}

Status MaterialAssignment::validate(const MaterialDatabase& database,
                                    const std::string& what) const {
  for (int c = 0; c < kNumCategories; ++c) {
    if (!database.find(material_names[c])) {
      return makeError("{}: category '{}' is assigned unknown material '{}'", what,
                       kCategoryNames[c], material_names[c]);
    }
  }
  return {};
}

Status MaterialAssignment::checkUsedCategories(const MaterialDatabase& database,
                                               const std::array<bool, kNumCategories>& used,
                                               const std::string& assignment_what,
                                               const std::string& database_what,
                                               const std::string& user) const {
  for (int c = 0; c < kNumCategories; ++c) {
    if (!used[c] || database.find(material_names[c])) continue;
    const std::string_view category = kCategoryNames[c];
    if (!listed[c] && material_names[c] == kCategoryDefaultMaterial[c]) {
      return makeError(
          "{}: category '{}' is not listed, so it keeps the paper's material '{}', which is not in "
          "{} ({} has {} surfaces); list \"{}\" with a material of {} in {}",
          assignment_what, category, material_names[c], database_what, user, category, category,
          database_what, assignment_what);
    }
    return makeError(
        "{}: category '{}' is assigned unknown material '{}' (not in {}; {} has {} "
        "surfaces)",
        assignment_what, category, material_names[c], database_what, user, category);
  }
  return {};
}

std::filesystem::path defaultMaterialsPath() { return dataDir() / "materials" / "materials.json"; }
std::filesystem::path defaultAssignmentPath() {
  return dataDir() / "materials" / "category_materials.json";
}

std::string normalizedMaterialName(std::string_view name) {
  std::string out;
  for (char c : name) {
    if (c == ' ' || c == '-' || c == '_') continue;
    out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  return out;
}

}  // namespace sonomap::acoustics
