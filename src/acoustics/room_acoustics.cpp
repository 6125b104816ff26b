#include "sonomap/acoustics/room_acoustics.hpp"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "sonomap/core/atomic_file.hpp"

namespace sonomap::acoustics {

Expected<RoomAcousticsReport> analyzeRoom(const map::VoxelMap& map,
                                          const MaterialDatabase& database,
                                          const MaterialAssignment& assignment,
                                          const RoomAcousticsOptions& options) {
  auto grid = OccupancyGrid::build(map, options.grid);
  if (!grid) return makeError("acoustics: {}", grid.error().message);
  const SurfaceSummary surfaces = analyzeSurfaces(*grid, options.surfaces);
  const VolumeSummary volume = analyzeVolume(*grid);
  return analyzeRoom(surfaces, volume, database, assignment, options);
}

Expected<RoomAcousticsReport> analyzeRoom(const SurfaceSummary& surfaces,
                                          const VolumeSummary& volume,
                                          const MaterialDatabase& database,
                                          const MaterialAssignment& assignment,
                                          const RoomAcousticsOptions& options) {
  // Only the categories with surfaces need a material (a partial --assignment with your own
  // --materials leaves the others at the paper's, possibly absent from the database).
  std::array<bool, kNumCategories> used{};
  for (int c = 0; c < kNumCategories; ++c) used[c] = surfaces.area_by_category_m2[c] > 0.0;
  if (Status s = assignment.checkUsedCategories(database, used, "material assignment",
                                                "the material database", "the map");
      !s)
    return s.error();
  RoomAcousticsReport report;
  report.resolution_m = surfaces.resolution_m;
  report.volume = volume;
  report.surface_area_m2 = surfaces.total_area_m2;
  report.unknown_area_m2 = surfaces.unknown_area_m2;
  report.staircase_area_m2 = surfaces.staircase_area_m2;
  report.surface_voxels = surfaces.voxels.size();
  if (surfaces.voxels.empty()) {
    return makeError(
        "acoustics: the map has no surface (no occupied voxel borders observed free space)");
  }

  // Categories sharing a material are one row.
  for (int c = 0; c < kNumCategories; ++c) {
    if (surfaces.area_by_category_m2[c] <= 0.0) continue;
    const Material* m = database.find(assignment.material_names[c]);
    auto it = std::find_if(report.materials.begin(), report.materials.end(),
                           [&](const MaterialReport& r) { return r.name == m->name; });
    if (it == report.materials.end()) {
      report.materials.push_back({m->name, {}, 0.0, m->analysisAbsorption(), {}});
      it = report.materials.end() - 1;
    }
    it->categories.push_back(static_cast<std::uint8_t>(c));
    it->area_m2 += surfaces.area_by_category_m2[c];
  }
  for (auto& r : report.materials) {
    for (int b = 0; b < kNumAnalysisBands; ++b)
      r.absorption_area_m2[b] = r.area_m2 * r.absorption[b];
  }
  std::sort(report.materials.begin(), report.materials.end(),
            [](const MaterialReport& a, const MaterialReport& b) { return a.area_m2 > b.area_m2; });

  std::vector<MaterialArea> areas;
  for (const auto& r : report.materials) areas.push_back({r.name, r.area_m2, r.absorption});
  if (report.unknown_area_m2 > 0.0) {
    if (!options.unknown_material.empty()) {
      const Material* m = database.find(options.unknown_material);
      if (!m) {
        return makeError("acoustics: unknown material '{}' for surfaces without a category",
                         options.unknown_material);
      }
      areas.push_back({m->name, report.unknown_area_m2, m->analysisAbsorption()});
      report.unknown_treatment = "material " + m->name;
    } else if (areas.empty()) {
      return makeError(
          "acoustics: no surface has a known material (all {:.2f} m2 are unknown); name a material "
          "for them "
          "(--unknown-material)",
          report.unknown_area_m2);
    } else {
      // Absorbs like the known surfaces on average: scale every known row up by the unknown area.
      double known = 0.0;
      for (const auto& a : areas) known += a.area_m2;
      for (auto& a : areas) a.area_m2 *= (known + report.unknown_area_m2) / known;
      report.unknown_treatment = "mean of the known surfaces";
    }
  }
  auto rt = computeReverberation(volume.volume_m3, areas, options.reverberation);
  if (!rt) return makeError("acoustics: {}", rt.error().message);
  report.reverberation = *rt;
  return report;
}

namespace {

nlohmann::json bandsJson(const BandValues& v) {
  nlohmann::json a = nlohmann::json::array();
  for (double x : v) a.push_back(std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr));
  return a;
}

}  // namespace

std::string reportToJson(const RoomAcousticsReport& r, int indent) {
  nlohmann::json j;
  const auto& rt = r.reverberation;
  j["volume_m3"] = r.volume.volume_m3;
  j["volume_method"] = r.volume.method == VolumeMethod::kEnclosed ? "enclosed" : "observed_free";
  j["enclosed_volume_m3"] = r.volume.enclosed_m3;
  j["observed_free_volume_m3"] = r.volume.observed_free_m3;
  j["surface_area_m2"] = r.surface_area_m2;
  j["unknown_area_m2"] = r.unknown_area_m2;
  j["unknown_treatment"] = r.unknown_treatment;
  j["staircase_area_m2"] = r.staircase_area_m2;
  j["surface_voxels"] = r.surface_voxels;
  j["resolution_m"] = r.resolution_m;
  j["bands_hz"] = bandsJson(rt.bands_hz);
  j["rt60_sabine_s"] = bandsJson(rt.rt60_sabine_s);
  j["rt60_eyring_s"] = bandsJson(rt.rt60_eyring_s);
  j["mean_absorption"] = bandsJson(rt.mean_absorption);
  j["absorption_area_m2"] = bandsJson(rt.absorption_area_m2);
  j["air_attenuation_per_m"] = bandsJson(rt.air_attenuation_per_m);
  j["speed_of_sound_m_s"] = rt.speed_of_sound_m_s;
  j["materials"] = nlohmann::json::array();
  for (const auto& m : r.materials) {
    nlohmann::json cats = nlohmann::json::array();
    for (auto c : m.categories) cats.push_back(std::string(categoryName(c)));
    j["materials"].push_back({{"name", m.name},
                              {"categories", cats},
                              {"area_m2", m.area_m2},
                              {"absorption", bandsJson(m.absorption)},
                              {"absorption_area_m2", bandsJson(m.absorption_area_m2)}});
  }
  return j.dump(indent);
}

std::string reportToText(const RoomAcousticsReport& r) {
  const auto& rt = r.reverberation;
  std::string s;
  s += fmt::format("volume: {:.2f} m3 ({}; observed free {:.2f} m3)\n", r.volume.volume_m3,
                   r.volume.method == VolumeMethod::kEnclosed
                       ? "enclosed interior"
                       : "observed free space, map not closed",
                   r.volume.observed_free_m3);
  s += fmt::format("surface area: {:.2f} m2 in {} voxels at {} m (unknown material: {:.2f} m2{})\n",
                   r.surface_area_m2, r.surface_voxels, r.resolution_m, r.unknown_area_m2,
                   r.unknown_treatment.empty() ? "" : ", treated as " + r.unknown_treatment);
  s += fmt::format("\n{:<24} {:>10}", "material", "area m2");
  for (double f : rt.bands_hz) s += fmt::format(" {:>6.0f}", f);
  s += "  (absorption per band, Hz)\n";
  for (const auto& m : r.materials) {
    s += fmt::format("{:<24} {:>10.2f}", m.name, m.area_m2);
    for (double a : m.absorption) s += fmt::format(" {:>6.2f}", a);
    s += "\n";
  }
  s += fmt::format("{:<24} {:>10}", "mean absorption", "");
  for (double a : rt.mean_absorption) s += fmt::format(" {:>6.3f}", a);
  s += fmt::format("\n{:<24} {:>10}", "RT60 Sabine (s)", "");
  for (double t : rt.rt60_sabine_s) s += fmt::format(" {:>6.2f}", t);
  s += fmt::format("\n{:<24} {:>10}", "RT60 Eyring (s)", "");
  for (double t : rt.rt60_eyring_s) s += fmt::format(" {:>6.2f}", t);
  s += "\n";
  return s;
}

Status writeReportJson(const RoomAcousticsReport& report, const std::filesystem::path& path) {
  const std::string text = reportToJson(report);
  return writeFileAtomically(path, [&](std::ostream& out) -> Status {
    out << text << '\n';
    if (!out) return makeError("{}: write error", path.string());
    return {};
  });
}

}  // namespace sonomap::acoustics
