#pragma once
// The room acoustics a map implies: surfaces per material, volume, Sabine / Eyring RT60; and
// the JSON report of it (the `sonomap acoustics --json` output).

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "sonomap/acoustics/material_database.hpp"
#include "sonomap/acoustics/reverberation.hpp"
#include "sonomap/acoustics/room_envelope.hpp"
#include "sonomap/acoustics/surface_analysis.hpp"
#include "sonomap/map/voxel_map.hpp"

namespace sonomap::acoustics {

struct RoomAcousticsOptions {
  OccupancyGridOptions grid;
  SurfaceOptions surfaces;
  ReverberationOptions reverberation;
  /// Material of surfaces without a known category; empty: they absorb like the area-weighted
  /// mean of the known surfaces (they still count in the area S).
  std::string unknown_material;
  /// A scan that is not closed is closed by its envelope (floor, ceiling, walls; on by default,
  /// `envelope.enabled = false` keeps the observed free volume and the observed surfaces).
  EnvelopeOptions envelope;
};

struct MaterialReport {
  std::string name;
  std::vector<std::uint8_t> categories;  ///< categories assigned this material (empty: unknown)
  double area_m2 = 0.0;                  ///< observed + inferred
  double observed_area_m2 = 0.0;         ///< surfaces seen in the scan
  double inferred_area_m2 = 0.0;         ///< surfaces the envelope closed (0 without it)
  BandValues absorption{};
  BandValues absorption_area_m2{};  ///< area * absorption (Sabine's A of this material)
};

struct RoomAcousticsReport {
  double resolution_m = 0.0;
  VolumeSummary volume;
  double surface_area_m2 = 0.0;    ///< all surface voxels, unknown included
  double unknown_area_m2 = 0.0;    ///< surface voxels without a known category
  double staircase_area_m2 = 0.0;  ///< exposed faces * res^2 (uncorrected, for comparison)
  std::size_t surface_voxels = 0;
  std::vector<MaterialReport> materials;  ///< known materials by area, descending
  std::string unknown_treatment;          ///< how unknown surfaces entered the RT60
  double observed_area_m2 = 0.0;          ///< surface_area_m2 seen in the scan
  double inferred_area_m2 = 0.0;          ///< surface_area_m2 the envelope closed
  double unknown_inferred_area_m2 = 0.0;  ///< inferred on planes without an observed material
  /// "used", "off", "not needed: the scan is closed", or why it could not be found.
  std::string envelope_status;
  std::optional<EnvelopeSummary> envelope;  ///< set when volume.method is kEnvelope
  ReverberationResult reverberation;
};

/// Analyses `map`: surfaces, volume, per-material areas and RT60. A map that is not closed is
/// closed by its envelope (options.envelope); if none is found, the observed free volume and the
/// observed surfaces are used and envelope_status says why.
[[nodiscard]] Expected<RoomAcousticsReport> analyzeRoom(const map::VoxelMap& map,
                                                        const MaterialDatabase& database,
                                                        const MaterialAssignment& assignment,
                                                        const RoomAcousticsOptions& options = {});

/// The same from surfaces and a volume already computed (for callers that also mesh the map).
[[nodiscard]] Expected<RoomAcousticsReport> analyzeRoom(const SurfaceSummary& surfaces,
                                                        const VolumeSummary& volume,
                                                        const MaterialDatabase& database,
                                                        const MaterialAssignment& assignment,
                                                        const RoomAcousticsOptions& options = {});

/// The report as one JSON object: volume_m3, surface_area_m2, bands_hz, rt60_sabine_s,
/// rt60_eyring_s, materials: [{name, area_m2, absorption}], and details (docs/acoustics.md).
[[nodiscard]] std::string reportToJson(const RoomAcousticsReport& report, int indent = 2);
/// A human-readable table.
[[nodiscard]] std::string reportToText(const RoomAcousticsReport& report);
/// Writes reportToJson atomically.
[[nodiscard]] Status writeReportJson(const RoomAcousticsReport& report,
                                     const std::filesystem::path& path);

}  // namespace sonomap::acoustics
