#pragma once
// Triangle meshes with a material name per face, read from OBJ (`usemtl`) or PLY (a face
// property), for voxelizing designed rooms and CAD models.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "sonomap/core/error.hpp"
#include "sonomap/core/image.hpp"

namespace sonomap::exporting {

struct TriangleMesh {
  struct Triangle {
    std::array<std::uint32_t, 3> vertices{};
    std::uint32_t material = 0;  ///< index into material_names
  };
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Rgb8> colors;  ///< empty, or one per vertex
  std::vector<Triangle> triangles;
  std::vector<std::string> material_names;  ///< "" for faces without a material
  /// Where each material name first appears ("room.obj: line 12"), for error messages.
  std::vector<std::string> material_origins;
  std::string source;  ///< the file it came from
};

/// Wavefront OBJ: `v x y z [r g b]`, `f` with v, v/vt, v/vt/vn, v//vn and negative indices
/// (polygons are fanned into triangles), `usemtl name`; other statements are ignored.
[[nodiscard]] Expected<TriangleMesh> readObj(const std::filesystem::path& path);

/// PLY (ascii, binary_little_endian, binary_big_endian): vertex x, y, z (and red, green, blue);
/// face vertex_indices (or vertex_index) lists. The face material is one of
///   - an integer face property `material` (or `material_index`) naming the material through
///     header lines `comment material <index> <name>`;
///   - an integer face property `category` (0..7 as core/category.hpp, 255 unknown), whose
///     material name is the category name.
[[nodiscard]] Expected<TriangleMesh> readPly(const std::filesystem::path& path);

/// readObj / readPly on a file's contents already in memory; `source` names it in errors (tests,
/// fuzzing).
[[nodiscard]] Expected<TriangleMesh> parseObj(std::string_view text, const std::string& source);
[[nodiscard]] Expected<TriangleMesh> parsePly(std::string_view text, const std::string& source);

/// readObj or readPly by extension (.obj / .ply, any case).
[[nodiscard]] Expected<TriangleMesh> readMesh(const std::filesystem::path& path);

}  // namespace sonomap::exporting
