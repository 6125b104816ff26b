// Bad OBJ and PLY files (docs/reliability.md): exact messages naming the file, the line or byte
// offset and the problem.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "sonomap/export/mesh_io.hpp"

namespace sonomap::exporting {
namespace {

std::string objError(std::string_view text) {
  auto mesh = parseObj(text, "room.obj");
  return mesh ? std::string("(accepted)") : mesh.error().message;
}
std::string plyError(std::string_view text) {
  auto mesh = parsePly(text, "room.ply");
  return mesh ? std::string("(accepted)") : mesh.error().message;
}

constexpr const char* kTriangle = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";

TEST(BadObj, EmptyAndFacelessFiles) {
  EXPECT_EQ(objError(""), "room.obj: no faces");
  EXPECT_EQ(objError(kTriangle), "room.obj: no faces");
}

TEST(BadObj, VertexLines) {
  EXPECT_EQ(objError("v 1 2\n"), "room.obj: line 1: 'v' needs x y z [r g b]");
  EXPECT_EQ(objError("v 0 0 0\nv 1 x 0\n"), "room.obj: line 2: 'x' is not a finite number");
  EXPECT_EQ(objError("v nan 0 0\n"), "room.obj: line 1: 'nan' is not a finite number");
  EXPECT_EQ(objError("v 0 inf 0\n"), "room.obj: line 1: 'inf' is not a finite number");
  EXPECT_EQ(objError("v 0 0 1e999\n"), "room.obj: line 1: '1e999' is not a finite number");
}

TEST(BadObj, FaceIndices) {
  const std::string v(kTriangle);
  EXPECT_EQ(objError(v + "f 1 2 4\n"),
            "room.obj: line 4: vertex index 4 is out of range (only 3 vertices so far)");
  EXPECT_EQ(objError(v + "f -4 1 2\n"),
            "room.obj: line 4: vertex index -4 is out of range (only 3 vertices so far)");
  EXPECT_EQ(objError(v + "f 0 1 2\n"), "room.obj: line 4: '0' is not a vertex index");
  EXPECT_EQ(objError(v + "f 1 2 a/1\n"), "room.obj: line 4: 'a/1' is not a vertex index");
  EXPECT_EQ(objError(v + "f 1 2 99999999999999999999\n"),
            "room.obj: line 4: '99999999999999999999' is not a vertex index");
  EXPECT_EQ(objError(v + "f 1 2\n"), "room.obj: line 4: a face needs at least 3 vertices");
  // Faces may only use vertices defined before them.
  EXPECT_EQ(objError("v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n"),
            "room.obj: line 3: vertex index 3 is out of range (only 2 vertices so far)");
  EXPECT_EQ(objError(v + "usemtl\nf 1 2 3\n"),
            "room.obj: line 4: 'usemtl' without a material name");
}

TEST(BadObj, MissingEmptyAndFolderFiles) {
  const auto dir = std::filesystem::temp_directory_path() / "sonomap_bad_obj";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "empty.obj").close();
  auto missing = readObj(dir / "nope.obj");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().message, (dir / "nope.obj").string() + ": file not found");
  auto empty = readObj(dir / "empty.obj");
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.error().message, (dir / "empty.obj").string() + ": file is empty");
  auto folder = readObj(dir);
  ASSERT_FALSE(folder.ok());
  EXPECT_EQ(folder.error().message, dir.string() + ": not a regular file");
  auto unknown = readMesh(dir / "room.stl");
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.error().message,
            (dir / "room.stl").string() + ": unknown mesh format '.stl' (expected .obj or .ply)");
  std::filesystem::remove_all(dir);
}

std::string plyHeader(const std::string& format, std::size_t vertices, std::size_t faces) {
  return "ply\nformat " + format + " 1.0\ncomment material 0 concrete\nelement vertex " +
         std::to_string(vertices) +
         "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n"
         "property uchar green\nproperty uchar blue\nelement face " +
         std::to_string(faces) +
         "\nproperty list uchar int vertex_indices\nproperty uchar material\nend_header\n";
}
constexpr const char* kAsciiBody = "0 0 0 1 2 3\n1 0 0 1 2 3\n0 1 0 1 2 3\n3 0 1 2 0\n";

TEST(BadPly, GoodFileIsAccepted) {
  EXPECT_EQ(plyError(plyHeader("ascii", 3, 1) + kAsciiBody), "(accepted)");
}

TEST(BadPly, HeaderProblems) {
  EXPECT_EQ(plyError(""), "room.ply: the header has no end_header line");
  EXPECT_EQ(plyError("plx\nformat ascii 1.0\nend_header\n"),
            "room.ply: line 1: not a PLY file (no 'ply' magic)");
  EXPECT_EQ(plyError("ply\nformat ascii 1.0\nelement vertex 3\n"),
            "room.ply: the header has no end_header line");
  EXPECT_EQ(plyError("ply\nelement vertex 0\nend_header\n"),
            "room.ply: the header has no format line");
  EXPECT_EQ(plyError("ply\nformat binary_middle_endian 1.0\nend_header\n"),
            "room.ply: line 2: unknown PLY format 'binary_middle_endian'");
  EXPECT_EQ(plyError("ply\nformat ascii 1.0\nelement vertex -1\nend_header\n"),
            "room.ply: line 3: bad element line");
  EXPECT_EQ(plyError("ply\nformat ascii 1.0\nproperty float x\nend_header\n"),
            "room.ply: line 3: property before any element");
  EXPECT_EQ(plyError("ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n"),
            "room.ply: line 4: unknown property type 'float128'");
  EXPECT_EQ(plyError("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n"),
            "room.ply: the vertex element lacks x, y or z");
}

TEST(BadPly, CountsBeyondTheFileSize) {
  // A header announcing a billion vertices over a few bytes fails at the end of the data,
  // without reserving memory for the count.
  const std::string ascii = plyHeader("ascii", 1000000000, 1) + "0 0 0 1 2 3\n";
  EXPECT_EQ(plyError(ascii),
            "room.ply: line 16: the file is truncated (expected more element data)");
  const std::string header = plyHeader("binary_little_endian", 4000000000u, 1);
  const std::string binary = header + std::string(15, '\0');
  EXPECT_EQ(plyError(binary), fmt::format("room.ply: byte {}: the file is truncated (expected "
                                          "more element data)",
                                          header.size() + 15));
}

TEST(BadPly, FaceProblems) {
  const std::string v = "0 0 0 1 2 3\n1 0 0 1 2 3\n0 1 0 1 2 3\n";
  EXPECT_EQ(plyError(plyHeader("ascii", 3, 1) + v + "3 0 1 7 0\n"),
            "room.ply: line 18: face 0: vertex index 7 out of range (3 vertices)");
  EXPECT_EQ(plyError(plyHeader("ascii", 3, 1) + v + "3 0 -1 2 0\n"),
            "room.ply: line 18: face 0: vertex index -1 out of range (3 vertices)");
  EXPECT_EQ(plyError(plyHeader("ascii", 3, 1) + v + "2 0 1 0\n"),
            "room.ply: line 18: face 0 has fewer than 3 vertices");
  EXPECT_EQ(plyError(plyHeader("ascii", 3, 1) + v + "3 0 1 2 5\n"),
            "room.ply: line 18: face 0: material 5 has no 'comment material 5 <name>' header line");
  EXPECT_EQ(plyError(plyHeader("ascii", 3, 1) + v + "3 0 1 x 0\n"),
            "room.ply: line 18: 'x' is not a number");
  EXPECT_EQ(plyError(plyHeader("ascii", 3, 0) + v), "room.ply: no faces");
  const std::string cat =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty "
      "float z\nelement face 1\nproperty list uchar int vertex_indices\nproperty int "
      "category\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
  EXPECT_EQ(plyError(cat + "3 0 1 2 9\n"),
            "room.ply: line 14: face 0: category 9 is not 0..7 or 255");
  EXPECT_EQ(plyError(cat + "3 0 1 2 255\n"), "(accepted)");
  const std::string no_material =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty "
      "float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 "
      "0 0\n0 1 0\n3 0 1 2\n";
  EXPECT_NE(plyError(no_material).find("room.ply: faces carry no material"), std::string::npos);
}

TEST(BadPly, BinaryListLengthAndNonFiniteValues) {
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\nproperty float "
      "y\nproperty float z\nproperty float red\nproperty float green\nproperty float blue\nelement "
      "face "
      "1\nproperty list ushort int vertex_indices\nproperty int category\nend_header\n";
  std::string body(24, '\0');
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(body.data() + 12, &nan, 4);  // red = NaN: a color, not geometry; becomes 0
  const std::uint16_t length = 2000;
  body.append(reinterpret_cast<const char*>(&length), 2);
  EXPECT_EQ(plyError(header + body),
            fmt::format("room.ply: byte {}: bad list length 2000", header.size() + 26));
  std::string bad_vertex(24, '\0');
  std::memcpy(bad_vertex.data() + 4, &nan, 4);  // y = NaN
  EXPECT_EQ(plyError(header + bad_vertex),
            fmt::format("room.ply: byte {}: vertex 0 is not finite", header.size() + 24));
}

// Found by the ply fuzz target (fuzz/regressions/ply/): float list lengths, indices and materials
// may be NaN or fractional in binary files; converting those to integers was undefined.
TEST(BadPly, FloatListLengthsIndicesAndMaterials) {
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float "
      "y\nproperty float z\nelement face 1\nproperty list float float vertex_indices\nproperty "
      "float category\nend_header\n";
  const std::string vertices(36, '\0');
  const auto floats = [](std::initializer_list<float> values) {
    std::string out;
    for (float v : values) out.append(reinterpret_cast<const char*>(&v), 4);
    return out;
  };
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::size_t face_at = header.size() + 36;
  EXPECT_EQ(plyError(header + vertices + floats({nan})),
            fmt::format("room.ply: byte {}: bad list length nan", face_at + 4));
  EXPECT_EQ(plyError(header + vertices + floats({2.5f})),
            fmt::format("room.ply: byte {}: bad list length 2.5", face_at + 4));
  EXPECT_EQ(
      plyError(header + vertices + floats({3, 0, nan, 2, 0})),
      fmt::format("room.ply: byte {}: face 0: vertex index nan is not an integer", face_at + 12));
  EXPECT_EQ(
      plyError(header + vertices + floats({3, 0, 1.5f, 2, 0})),
      fmt::format("room.ply: byte {}: face 0: vertex index 1.5 is not an integer", face_at + 12));
  EXPECT_EQ(
      plyError(header + vertices + floats({3, 0, 1, 2, nan})),
      fmt::format("room.ply: byte {}: face 0: category nan is not 0..7 or 255", face_at + 20));
  EXPECT_EQ(plyError(header + vertices + floats({3, 0, 1, 2, 1})), "(accepted)");
}

// Found by the ply fuzz target (fuzz/regressions/ply/two_vertex_elements.ply): a second vertex
// element without colors left fewer colors than vertices.
TEST(BadPly, SecondVertexElement) {
  EXPECT_EQ(plyError("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float "
                     "y\nproperty float z\nelement vertex 1\nproperty float x\nend_header\n"),
            "room.ply: line 7: a second 'vertex' element");
}

// Found by the ply fuzz target (fuzz/regressions/ply/huge_empty_element.ply): an element with a
// huge count and no properties looped for hours without reading anything.
TEST(BadPly, HugeElementWithoutPropertiesIsSkipped) {
  const std::string header =
      "ply\nformat ascii 1.0\nelement junk 1000000000000\ncomment material 0 concrete\nelement "
      "vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty "
      "list uchar int vertex_indices\nproperty uchar material\nend_header\n";
  EXPECT_EQ(plyError(header + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2 0\n"), "(accepted)");
}

}  // namespace
}  // namespace sonomap::exporting
