#pragma once
// Surface meshes of a voxel map for acoustic simulators: the faces between occupied voxels and
// non-occupied neighbours, merged into rectangles (greedy meshing) per material, written as
// OBJ + MTL + a JSON sidecar of absorption per band, or as glTF 2.0 (.gltf with an embedded
// base64 buffer, or .glb) with one primitive per material and the absorption in `extras`.

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sonomap/acoustics/material_database.hpp"
#include "sonomap/core/error.hpp"
#include "sonomap/core/image.hpp"
#include "sonomap/map/voxel_map.hpp"

namespace sonomap::exporting {

struct SurfaceMeshOptions {
  /// Faces toward unknown neighbours too (not only toward observed free space): closes the
  /// surfaces of partly scanned objects.
  bool faces_toward_unknown = true;
  /// Merge equal faces into rectangles; off: one quad per voxel face.
  bool greedy = true;
  /// Carry voxel colors (faces then merge only with equal colors: larger files). Voxels without
  /// a color get their category's display color.
  bool vertex_colors = true;
  /// Carry each voxel's material confidence (share of its histogram votes for its material),
  /// rounded to this step (faces then merge only with equal rounded confidence); glTF writes
  /// it as the vertex attribute `_CONFIDENCE`. 0: no confidence (every vertex gets 0).
  float confidence_step = 0.05f;
};

struct SurfaceMesh {
  /// One material: quads (4 vertex indices, counter-clockwise seen from outside the occupied
  /// voxel) over vertices with a normal and a color each.
  struct Group {
    std::uint8_t category = kUnknownLabel;
    std::string material;  ///< assigned material name; "unknown" for 255
    std::vector<Eigen::Vector3f> positions;
    std::vector<Eigen::Vector3f> normals;
    std::vector<Rgb8> colors;
    std::vector<float> confidences;  ///< per vertex, in [0, 1] (SurfaceMeshOptions)
    std::vector<std::array<std::uint32_t, 4>> quads;
    double area_m2 = 0.0;
    double confidence_area_m2 = 0.0;  ///< sum of area x confidence (mean = this / area_m2)
  };
  std::vector<Group> groups;    ///< by category id, unknown last
  std::size_t voxel_faces = 0;  ///< faces before merging
  double resolution_m = 0.0;

  [[nodiscard]] std::size_t quadCount() const;
  [[nodiscard]] std::size_t vertexCount() const;
};

/// Extracts the surface mesh of `map`; materials from `assignment`.
[[nodiscard]] Expected<SurfaceMesh> extractSurfaceMesh(
    const map::VoxelMap& map, const acoustics::MaterialAssignment& assignment,
    const SurfaceMeshOptions& options = {});

/// A name usable in OBJ/MTL (no spaces): "thick glass" -> "thick_glass".
[[nodiscard]] std::string objMaterialName(const std::string& material);

/// Writes `path` (.obj), `<stem>.mtl` and `<stem>.materials.json` beside it (absorption per
/// band of every material used, from `database`).
[[nodiscard]] Status writeObj(const SurfaceMesh& mesh, const acoustics::MaterialDatabase& database,
                              const std::filesystem::path& path);

/// Writes glTF 2.0: `.gltf` (JSON, buffer embedded as a base64 data URI) or `.glb` (binary).
/// Z-up world coordinates; the root node rotates them to glTF's Y-up. Attributes per vertex:
/// POSITION, NORMAL, COLOR_0 (voxel color), _CONFIDENCE (float); each material's `extras` hold
/// its category, area, mean confidence and absorption per band.
[[nodiscard]] Status writeGltf(const SurfaceMesh& mesh, const acoustics::MaterialDatabase& database,
                               const std::filesystem::path& path);

/// writeObj or writeGltf by extension (.obj, .gltf, .glb).
[[nodiscard]] Status writeSurfaceMesh(const SurfaceMesh& mesh,
                                      const acoustics::MaterialDatabase& database,
                                      const std::filesystem::path& path);

}  // namespace sonomap::exporting
