#pragma once
// Acoustic materials (random-incidence absorption per octave band) and the assignment of the 8
// acoustic categories to materials. The project's database is data/materials/materials.json;
// users may load their own of the same format.

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "sonomap/core/category.hpp"
#include "sonomap/core/error.hpp"

namespace sonomap::acoustics {

/// Octave bands a material may carry (63 Hz and 8 kHz only where the source has them).
inline constexpr int kNumOctaveBands = 8;
inline constexpr std::array<double, kNumOctaveBands> kOctaveBands_hz = {63,   125,  250,  500,
                                                                        1000, 2000, 4000, 8000};
/// The bands every material has and every analysis uses: 125 Hz - 4 kHz.
inline constexpr int kNumAnalysisBands = 6;
inline constexpr int kFirstAnalysisBand = 1;  ///< index of 125 Hz in kOctaveBands_hz
inline constexpr std::array<double, kNumAnalysisBands> kAnalysisBands_hz = {125,  250,  500,
                                                                            1000, 2000, 4000};

/// One value per analysis band (125 Hz - 4 kHz).
using BandValues = std::array<double, kNumAnalysisBands>;

struct Material {
  std::string name;          ///< unique key, e.g. "concrete"
  std::string description;   ///< what the source says it is
  std::string source;        ///< key of the database's `sources` (citation)
  std::string source_entry;  ///< the row's name in the source table
  std::string note;          ///< why this row was chosen (paper materials); may be empty
  /// Absorption per kOctaveBands_hz; NaN where the source has no value (only 63 Hz / 8 kHz).
  std::array<double, kNumOctaveBands> absorption{};
  /// Scattering per kOctaveBands_hz; NaN where unknown (all NaN for most materials).
  std::array<double, kNumOctaveBands> scattering{};

  [[nodiscard]] bool hasAbsorption(int band) const { return !std::isnan(absorption[band]); }
  /// Absorption at the analysis bands (125 Hz - 4 kHz), which every valid material has.
  [[nodiscard]] BandValues analysisAbsorption() const {
    BandValues out{};
    for (int i = 0; i < kNumAnalysisBands; ++i) out[i] = absorption[kFirstAnalysisBand + i];
    return out;
  }
};

class MaterialDatabase {
 public:
  /// Reads a database file (format: data/materials/materials.json; see docs/acoustics.md).
  [[nodiscard]] static Expected<MaterialDatabase> load(const std::filesystem::path& path);
  /// Parses database JSON text; `what` names the source in errors.
  [[nodiscard]] static Expected<MaterialDatabase> parse(std::string_view json_text,
                                                        const std::string& what);
  /// The project's database, dataDir()/materials/materials.json (sonomap/core/data_dir.hpp).
  [[nodiscard]] static Expected<MaterialDatabase> loadDefault();

  /// The material named `name` (exact match), or null.
  [[nodiscard]] const Material* find(std::string_view name) const;
  [[nodiscard]] const std::vector<Material>& materials() const { return materials_; }
  /// Scattering-only entries (diffusers, audience), name -> coefficients per kOctaveBands_hz.
  [[nodiscard]] const std::vector<Material>& scatteringEntries() const { return scattering_; }
  /// Citation text of a source key ("vorlaender2008"); empty if unknown.
  [[nodiscard]] std::string sourceCitation(std::string_view source) const;

  /// Adds a material (validated: unique name, coefficients in [0, 1], 125 Hz - 4 kHz present).
  [[nodiscard]] Status add(Material material, const std::string& what);

 private:
  std::vector<Material> materials_;
  std::vector<Material> scattering_;
  std::vector<std::pair<std::string, std::string>> sources_;
};

/// The material of each acoustic category (index = category id).
struct MaterialAssignment {
  std::array<std::string, kNumCategories> material_names;
  /// Categories the assignment file names; the others keep the paper's material.
  std::array<bool, kNumCategories> listed{};

  /// The paper's Table 1 (core/category.hpp kCategoryDefaultMaterial).
  [[nodiscard]] static MaterialAssignment paperDefault();
  /// Reads {"categories": {"wall": "concrete", ...}}; categories not listed keep the paper's
  /// material; every name must exist in `database`.
  [[nodiscard]] static Expected<MaterialAssignment> load(const std::filesystem::path& path,
                                                         const MaterialDatabase& database);
  [[nodiscard]] static Expected<MaterialAssignment> parse(std::string_view json_text,
                                                          const std::string& what,
                                                          const MaterialDatabase& database);
  /// Checks that every assigned material exists in `database`.
  [[nodiscard]] Status validate(const MaterialDatabase& database, const std::string& what) const;
  /// Checks the material of every category in `used` (those a map or mesh has) exists in
  /// `database`. A category not listed keeps the paper's material, which a user's database may
  /// lack: errors name `assignment_what` (the file), the category, the material, `database_what`
  /// and `user` (what has that category, e.g. the map file).
  [[nodiscard]] Status checkUsedCategories(const MaterialDatabase& database,
                                           const std::array<bool, kNumCategories>& used,
                                           const std::string& assignment_what,
                                           const std::string& database_what,
                                           const std::string& user) const;
};

/// dataDir()/materials/materials.json and .../category_materials.json.
[[nodiscard]] std::filesystem::path defaultMaterialsPath();
[[nodiscard]] std::filesystem::path defaultAssignmentPath();

/// Lower-case, with ' ', '-' and '_' removed: how mesh material names are matched ("Thick_Glass"
/// matches "thick glass").
[[nodiscard]] std::string normalizedMaterialName(std::string_view name);

}  // namespace sonomap::acoustics
