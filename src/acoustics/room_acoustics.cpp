#include "sonomap/acoustics/room_acoustics.hpp"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "sonomap/core/atomic_file.hpp"

namespace sonomap::acoustics {

namespace {

/// Per-category areas split into observed and inferred (all observed without the envelope).
EnvelopeAreas observedOnly(const SurfaceSummary& surfaces) {
  EnvelopeAreas a;
  a.observed_by_category_m2 = surfaces.area_by_category_m2;
  a.observed_unknown_m2 = surfaces.unknown_area_m2;
  a.observed_m2 = surfaces.total_area_m2;
  return a;
}

/// One row per material (categories sharing a material are one row), largest first.
std::vector<MaterialReport> materialRows(const SurfaceSummary& surfaces, const EnvelopeAreas& split,
                                         const MaterialDatabase& database,
                                         const MaterialAssignment& assignment) {
  std::vector<MaterialReport> rows;
  for (int c = 0; c < kNumCategories; ++c) {
    if (surfaces.area_by_category_m2[c] <= 0.0) continue;
    const Material* m = database.find(assignment.material_names[c]);
    auto it = std::find_if(rows.begin(), rows.end(),
                           [&](const MaterialReport& r) { return r.name == m->name; });
    if (it == rows.end()) {
      rows.push_back({m->name, {}, 0.0, 0.0, 0.0, m->analysisAbsorption(), {}});
      it = rows.end() - 1;
    }
    it->categories.push_back(static_cast<std::uint8_t>(c));
    it->area_m2 += surfaces.area_by_category_m2[c];
    it->observed_area_m2 += split.observed_by_category_m2[c];
    it->inferred_area_m2 += split.inferred_by_category_m2[c];
  }
  for (auto& r : rows) {
    for (int b = 0; b < kNumAnalysisBands; ++b)
      r.absorption_area_m2[b] = r.area_m2 * r.absorption[b];
  }
  std::sort(rows.begin(), rows.end(),
            [](const MaterialReport& a, const MaterialReport& b) { return a.area_m2 > b.area_m2; });
  return rows;
}

Expected<RoomAcousticsReport> buildReport(const SurfaceSummary& surfaces,
                                          const VolumeSummary& volume, const EnvelopeAreas& split,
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
  report.observed_area_m2 = split.observed_m2;
  report.inferred_area_m2 = split.inferred_m2;
  report.unknown_inferred_area_m2 = split.inferred_unknown_m2;
  if (surfaces.voxels.empty()) {
    return makeError(
        "acoustics: the map has no surface (no occupied voxel borders observed free space)");
  }
  report.materials = materialRows(surfaces, split, database, assignment);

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

/// The report of the scan closed by its envelope; an Error if no envelope is found.
Expected<RoomAcousticsReport> envelopeReport(const OccupancyGrid& grid,
                                             const SurfaceSummary& surfaces,
                                             const VolumeSummary& volume,
                                             const MaterialDatabase& database,
                                             const MaterialAssignment& assignment,
                                             const RoomAcousticsOptions& options) {
  auto envelope = buildRoomEnvelope(grid, surfaces, options.envelope);
  if (!envelope) return envelope.error();
  const SurfaceSummary closed_surfaces = analyzeSurfaces(envelope->closed, options.surfaces);
  const VolumeSummary closed_volume = analyzeVolume(envelope->closed);
  if (closed_volume.method != VolumeMethod::kEnclosed)
    return makeError("envelope: the closed scan encloses no room");
  VolumeSummary v = volume;
  v.envelope_m3 = closed_volume.enclosed_m3;
  v.method = VolumeMethod::kEnvelope;
  v.volume_m3 = v.envelope_m3;
  auto report = buildReport(closed_surfaces, v, splitEnvelopeAreas(*envelope, closed_surfaces),
                            database, assignment, options);
  if (report) {
    report->envelope_status = "used";
    report->envelope = envelope->summary;
  }
  return report;
}

}  // namespace

Expected<RoomAcousticsReport> analyzeRoom(const map::VoxelMap& map,
                                          const MaterialDatabase& database,
                                          const MaterialAssignment& assignment,
                                          const RoomAcousticsOptions& options) {
  auto grid = OccupancyGrid::build(map, options.grid);
  if (!grid) return makeError("acoustics: {}", grid.error().message);
  const SurfaceSummary surfaces = analyzeSurfaces(*grid, options.surfaces);
  const VolumeSummary volume = analyzeVolume(*grid);
  std::string status = "not needed: the scan is closed";
  if (volume.method != VolumeMethod::kEnclosed) {
    if (!options.envelope.enabled) {
      status = "off";
    } else {
      auto report = envelopeReport(*grid, surfaces, volume, database, assignment, options);
      // Errors of the materials are the user's, not the envelope's: report them as they are.
      if (report || report.error().message.rfind("envelope:", 0) != 0) return report;
      status = report.error().message;
    }
  }
  auto report = analyzeRoom(surfaces, volume, database, assignment, options);
  if (report) report->envelope_status = status;
  return report;
}

Expected<RoomAcousticsReport> analyzeRoom(const SurfaceSummary& surfaces,
                                          const VolumeSummary& volume,
                                          const MaterialDatabase& database,
                                          const MaterialAssignment& assignment,
                                          const RoomAcousticsOptions& options) {
  return buildReport(surfaces, volume, observedOnly(surfaces), database, assignment, options);
}

namespace {

nlohmann::json bandsJson(const BandValues& v) {
  nlohmann::json a = nlohmann::json::array();
  for (double x : v) a.push_back(std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr));
  return a;
}

const char* volumeMethodName(VolumeMethod m) {
  switch (m) {
    case VolumeMethod::kEnclosed:
      return "enclosed";
    case VolumeMethod::kEnvelope:
      return "envelope";
    case VolumeMethod::kObservedFree:
      break;
  }
  return "observed_free";
}

const char* shapeName(EnvelopeShape shape) {
  return shape == EnvelopeShape::kRectangle ? "rectangle" : "cut rectangle";
}

nlohmann::json envelopeJson(const EnvelopeSummary& e, double res) {
  nlohmann::json planes = nlohmann::json::array();
  for (const EnvelopePlane& p : e.planes) {
    if (p.observed_cells + p.inferred_cells == 0) continue;
    planes.push_back({{"name", p.name},
                      {"normal", {p.normal.x(), p.normal.y(), p.normal.z()}},
                      {"offset_m", p.offset_m},
                      {"observed_cells", p.observed_cells},
                      {"inferred_cells", p.inferred_cells}});
  }
  return {{"shape", shapeName(e.shape)},
          {"yaw_deg", e.yaw_deg},
          {"floor_z_m", e.floor_z_m},
          {"ceiling_z_m", e.ceiling_z_m},
          {"height_m", e.ceiling_z_m - e.floor_z_m},
          {"footprint_area_m2", e.footprint_area_m2},
          {"inferred_unknown_cells", e.inferred_unknown},
          {"inferred_object_cells", e.object_cells},
          {"cell_area_m2", res * res},
          {"planes", planes}};
}

}  // namespace

std::string reportToJson(const RoomAcousticsReport& r, int indent) {
  nlohmann::json j;
  const auto& rt = r.reverberation;
  j["volume_m3"] = r.volume.volume_m3;
  j["volume_method"] = volumeMethodName(r.volume.method);
  j["enclosed_volume_m3"] = r.volume.enclosed_m3;
  j["envelope_volume_m3"] = r.volume.envelope_m3;
  j["envelope_status"] = r.envelope_status;
  j["envelope"] = r.envelope ? envelopeJson(*r.envelope, r.resolution_m) : nlohmann::json(nullptr);
  j["observed_area_m2"] = r.observed_area_m2;
  j["inferred_area_m2"] = r.inferred_area_m2;
  j["unknown_inferred_area_m2"] = r.unknown_inferred_area_m2;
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
                              {"observed_area_m2", m.observed_area_m2},
                              {"inferred_area_m2", m.inferred_area_m2},
                              {"absorption", bandsJson(m.absorption)},
                              {"absorption_area_m2", bandsJson(m.absorption_area_m2)}});
  }
  return j.dump(indent);
}

namespace {

std::string volumeText(const RoomAcousticsReport& r) {
  const char* how = "observed free space, map not closed";
  if (r.volume.method == VolumeMethod::kEnclosed) how = "enclosed interior";
  if (r.volume.method == VolumeMethod::kEnvelope)
    how = "envelope of floor, ceiling and walls, map not closed";
  std::string s = fmt::format("volume: {:.2f} m3 ({}; observed free {:.2f} m3)\n",
                              r.volume.volume_m3, how, r.volume.observed_free_m3);
  if (r.envelope) {
    const EnvelopeSummary& e = *r.envelope;
    s += fmt::format(
        "envelope: {}, yaw {:.1f} deg, floor z {:.3f} m, ceiling z {:.3f} m, footprint {:.2f} m2; "
        "surfaces {:.2f} m2 observed + {:.2f} m2 inferred ({:.2f} m2 of unknown material)\n",
        shapeName(e.shape), e.yaw_deg, e.floor_z_m, e.ceiling_z_m, e.footprint_area_m2,
        r.observed_area_m2, r.inferred_area_m2, r.unknown_inferred_area_m2);
  } else if (r.volume.method != VolumeMethod::kEnclosed) {
    s += fmt::format("envelope: {}\n", r.envelope_status);
  }
  return s;
}

}  // namespace

std::string reportToText(const RoomAcousticsReport& r) {
  const auto& rt = r.reverberation;
  const bool split = r.envelope.has_value();
  std::string s = volumeText(r);
  s += fmt::format("surface area: {:.2f} m2 in {} voxels at {} m (unknown material: {:.2f} m2{})\n",
                   r.surface_area_m2, r.surface_voxels, r.resolution_m, r.unknown_area_m2,
                   r.unknown_treatment.empty() ? "" : ", treated as " + r.unknown_treatment);
  s += fmt::format("\n{:<24} {:>10}", "material", "area m2");
  if (split) s += fmt::format(" {:>9} {:>9}", "observed", "inferred");
  for (double f : rt.bands_hz) s += fmt::format(" {:>6.0f}", f);
  s += "  (absorption per band, Hz)\n";
  for (const auto& m : r.materials) {
    s += fmt::format("{:<24} {:>10.2f}", m.name, m.area_m2);
    if (split) s += fmt::format(" {:>9.2f} {:>9.2f}", m.observed_area_m2, m.inferred_area_m2);
    for (double a : m.absorption) s += fmt::format(" {:>6.2f}", a);
    s += "\n";
  }
  const std::string pad = split ? std::string(20, ' ') : std::string();
  s += fmt::format("{:<24} {:>10}{}", "mean absorption", "", pad);
  for (double a : rt.mean_absorption) s += fmt::format(" {:>6.3f}", a);
  s += fmt::format("\n{:<24} {:>10}{}", "RT60 Sabine (s)", "", pad);
  for (double t : rt.rt60_sabine_s) s += fmt::format(" {:>6.2f}", t);
  s += fmt::format("\n{:<24} {:>10}{}", "RT60 Eyring (s)", "", pad);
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
