// Mesh readers and the voxelizer: designed rooms analysed like scanned ones, against closed forms.

#include <cmath>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include <gtest/gtest.h>

#include "sonomap/acoustics/room_acoustics.hpp"
#include "sonomap/export/mesh_io.hpp"
#include "sonomap/export/mesh_voxelize.hpp"

namespace sonomap::exporting {
namespace {

namespace fs = std::filesystem;

fs::path tempDir() {
  const fs::path dir =
      fs::temp_directory_path() / ("sonomap_mesh_import_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

void writeFile(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

// An axis-aligned box as 6 quads (12 triangles), one material per side, in OBJ text. Vertex
// numbering continues from `base`.
std::string objBox(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                   const std::array<std::string, 6>& mat, int base) {
  std::string s;
  for (int i = 0; i < 8; ++i) {
    s += fmt::format("v {} {} {}\n", (i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(),
                     (i & 4) ? hi.z() : lo.z());
  }
  // Sides: -x, +x, -y, +y, -z (floor), +z (ceiling); corners by bit index.
  const int quads[6][4] = {{0, 2, 6, 4}, {1, 5, 7, 3}, {0, 4, 5, 1},
                           {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 6, 7, 5}};
  for (int q = 0; q < 6; ++q) {
    s += "usemtl " + mat[q] + "\n";
    s += fmt::format("f {} {} {} {}\n", base + quads[q][0], base + quads[q][1], base + quads[q][2],
                     base + quads[q][3]);
  }
  return s;
}

struct Analysis {
  acoustics::RoomAcousticsReport report;
  VoxelizeStats stats;
};

Analysis analyzeObj(const std::string& obj_text, double res, const std::string& name) {
  const fs::path path = tempDir() / name;
  writeFile(path, obj_text);
  auto mesh = readObj(path);
  EXPECT_TRUE(mesh.ok()) << (mesh.ok() ? "" : mesh.error().message);
  const auto assignment = acoustics::MaterialAssignment::paperDefault();
  VoxelizeOptions o;
  o.resolution_m = res;
  auto vox = voxelizeMesh(*mesh, assignment, o);
  EXPECT_TRUE(vox.ok()) << (vox.ok() ? "" : vox.error().message);
  auto db = acoustics::MaterialDatabase::loadDefault();
  EXPECT_TRUE(db.ok());
  acoustics::RoomAcousticsOptions ro;
  auto report = acoustics::analyzeRoom(vox->map, *db, assignment, ro);
  EXPECT_TRUE(report.ok()) << (report.ok() ? "" : report.error().message);
  return {*report, vox->stats};
}

// Sabine / Eyring of the true geometry (closed form) with the same atmosphere.
void expectRt60MatchesClosedForm(const acoustics::RoomAcousticsReport& r, double V,
                                 const std::vector<acoustics::MaterialArea>& truth) {
  auto expected = acoustics::computeReverberation(V, truth, {});
  ASSERT_TRUE(expected.ok());
  for (int b = 0; b < acoustics::kNumAnalysisBands; ++b) {
    EXPECT_NEAR(r.reverberation.rt60_sabine_s[b], expected->rt60_sabine_s[b],
                0.02 * expected->rt60_sabine_s[b])
        << b;
    EXPECT_NEAR(r.reverberation.rt60_eyring_s[b], expected->rt60_eyring_s[b],
                0.02 * expected->rt60_eyring_s[b])
        << b;
  }
}

std::vector<acoustics::MaterialArea> shoeboxTruth(double lx, double ly, double lz) {
  auto db = acoustics::MaterialDatabase::loadDefault();
  return {{"linoleum", lx * ly, db->find("linoleum")->analysisAbsorption()},
          {"plywood", lx * ly, db->find("plywood")->analysisAbsorption()},
          {"concrete", 2 * (lx + ly) * lz, db->find("concrete")->analysisAbsorption()}};
}

TEST(MeshImport, ShoeboxRoomMatchesClosedFormAreaVolumeAndRt60) {
  // Off-grid and on-grid placements: the half-open voxel rule must not make on-grid walls thicker.
  for (const Eigen::Vector3d& origin :
       {Eigen::Vector3d(0.013, 0.027, 0.011), Eigen::Vector3d(0.0, 0.0, 0.0)}) {
    const double lx = 4.0, ly = 5.0, lz = 3.0;
    const std::string obj =
        objBox(origin, origin + Eigen::Vector3d(lx, ly, lz),
               {"concrete", "concrete", "concrete", "concrete", "linoleum", "plywood"}, 1);
    const Analysis a = analyzeObj(obj, 0.05, "shoebox.obj");
    const auto& r = a.report;
    SCOPED_TRACE(origin.transpose());
    EXPECT_EQ(r.volume.method, acoustics::VolumeMethod::kEnclosed);
    EXPECT_NEAR(r.volume.volume_m3, lx * ly * lz, 0.02 * lx * ly * lz);
    EXPECT_NEAR(r.surface_area_m2, 2 * (lx * ly + ly * lz + lx * lz), 0.02 * 94.0);
    ASSERT_EQ(r.materials.size(), 3u);
    for (const auto& m : r.materials) {
      const double truth = m.name == "concrete" ? 2 * (lx + ly) * lz : lx * ly;
      EXPECT_NEAR(m.area_m2, truth, 0.02 * truth) << m.name;
    }
    EXPECT_DOUBLE_EQ(r.unknown_area_m2, 0.0);
    expectRt60MatchesClosedForm(r, lx * ly * lz, shoeboxTruth(lx, ly, lz));
  }
}

TEST(MeshImport, FurnitureInsideTheRoomKeepsItsInsideSolid) {
  const Eigen::Vector3d o(0.013, 0.027, 0.011);
  std::string obj = objBox(o, o + Eigen::Vector3d(4, 5, 3),
                           {"wall", "wall", "wall", "wall", "floor", "ceiling"}, 1);
  // A closed 1 x 0.6 x 0.8 m cabinet standing 1 m from the walls.
  const Eigen::Vector3d c0 = o + Eigen::Vector3d(1, 1, 0.2);
  obj += objBox(c0, c0 + Eigen::Vector3d(1.0, 0.6, 0.8),
                {"wood", "wood", "wood", "wood", "wood", "wood"}, 9);
  const Analysis a = analyzeObj(obj, 0.05, "furnished.obj");
  EXPECT_EQ(a.stats.enclosed_components, 2u);  // the room and the cabinet's inside
  const auto& r = a.report;
  const double cabinet_volume = 1.0 * 0.6 * 0.8, cabinet_area = 2 * (0.6 + 0.48 + 0.8);
  EXPECT_NEAR(r.volume.volume_m3, 60.0 - cabinet_volume, 0.02 * 60.0);
  const auto wood = std::find_if(r.materials.begin(), r.materials.end(),
                                 [](const auto& m) { return m.name == "wood"; });
  ASSERT_NE(wood, r.materials.end());
  EXPECT_NEAR(wood->area_m2, cabinet_area, 0.05 * cabinet_area);
}

TEST(MeshImport, UnknownMaterialNamesAreAnErrorUnlessADefaultIsGiven) {
  const fs::path path = tempDir() / "odd.obj";
  writeFile(
      path,
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nusemtl concrete\nf 1 2 3\nusemtl unobtanium\nf 1 2 4\n");
  auto mesh = readObj(path);
  ASSERT_TRUE(mesh.ok()) << mesh.error().message;
  const auto assignment = acoustics::MaterialAssignment::paperDefault();
  VoxelizeOptions o;
  o.fill_interior = false;
  auto bad = voxelizeMesh(*mesh, assignment, o);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find(path.string() + ": line 7: material 'unobtanium' is neither"),
            std::string::npos)
      << bad.error().message;
  o.default_material = "wood";
  auto ok = voxelizeMesh(*mesh, assignment, o);
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  ASSERT_EQ(ok->stats.material_categories.size(), 2u);
  EXPECT_EQ(ok->stats.material_categories[1].second, 5);  // wood -> furniture
  o.default_material = "nothing";
  EXPECT_FALSE(voxelizeMesh(*mesh, assignment, o).ok());
  // "Thick_Glass" is the window material under another spelling.
  EXPECT_EQ(categoryForMaterialName("Thick_Glass", assignment), std::optional<std::uint8_t>(3));
}

TEST(MeshImport, OpenMeshEnclosesNothingAndSaysSo) {
  const fs::path path = tempDir() / "open.obj";
  writeFile(path, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nusemtl floor\nf 1 2 3 4\n");
  auto mesh = readObj(path);
  ASSERT_TRUE(mesh.ok());
  auto vox = voxelizeMesh(*mesh, acoustics::MaterialAssignment::paperDefault(), {});
  ASSERT_FALSE(vox.ok());
  EXPECT_NE(vox.error().message.find("encloses no space"), std::string::npos)
      << vox.error().message;
  VoxelizeOptions o;
  o.outside_free = true;
  auto obj = voxelizeMesh(*mesh, acoustics::MaterialAssignment::paperDefault(), o);
  ASSERT_TRUE(obj.ok()) << obj.error().message;
  // A closed 1 m plate [0, 1]^2 at 5 cm: one layer (z = 0 belongs to the voxel above it), and its
  // far edges x = 1, y = 1 belong to a 21st voxel column and row.
  EXPECT_EQ(obj->stats.occupied_voxels, 21u * 21u);
  EXPECT_GT(obj->stats.outside_voxels, 0u);
}

// The seminar room of issue 14: 6.19 x 8.59 x 2.99 m, with a closed 1.5 x 0.1 x 0.6 m radiator.
std::string seminarRoom(bool with_ceiling, double mesh_units_per_m = 1.0) {
  const Eigen::Vector3d room = Eigen::Vector3d(6.19, 8.59, 2.99) * mesh_units_per_m;
  std::string obj = objBox(Eigen::Vector3d::Zero(), room,
                           {"wall", "wall", "wall", "wall", "floor", "ceiling"}, 1);
  if (!with_ceiling) obj.erase(obj.rfind("usemtl ceiling"));
  const Eigen::Vector3d r0 = Eigen::Vector3d(1.0, 0.05, 0.2) * mesh_units_per_m;
  const Eigen::Vector3d r1 = Eigen::Vector3d(2.5, 0.15, 0.8) * mesh_units_per_m;
  return obj + objBox(r0, r1, {"wood", "wood", "wood", "wood", "wood", "wood"}, 9);
}

Expected<VoxelizedMesh> voxelizeObj(const std::string& obj_text, const std::string& name,
                                    const VoxelizeOptions& o = {}) {
  const fs::path path = tempDir() / name;
  writeFile(path, obj_text);
  auto mesh = readObj(path);
  if (!mesh) return mesh.error();
  return voxelizeMesh(*mesh, acoustics::MaterialAssignment::paperDefault(), o);
}

TEST(MeshImport, OpenRoomIsNotClosedRatherThanARadiatorRoom) {
  // Ceiling faces deleted: the only enclosed space left is the radiator's inside (0.09 m3).
  auto open = voxelizeObj(seminarRoom(false), "open_room.obj");
  ASSERT_FALSE(open.ok());
  const std::string& msg = open.error().message;
  EXPECT_NE(msg.find((tempDir() / "open_room.obj").string() + ": the mesh is not closed"),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("close the mesh"), std::string::npos) << msg;
  // The closed room is the room; the radiator's inside stays solid.
  auto closed = voxelizeObj(seminarRoom(true), "closed_room.obj");
  ASSERT_TRUE(closed.ok()) << closed.error().message;
  EXPECT_EQ(closed->stats.enclosed_components, 2u);
  const double res = 0.05;
  EXPECT_GT(static_cast<double>(closed->stats.interior_voxels) * res * res * res, 150.0);
  // A seed says where the room is, whatever its size.
  VoxelizeOptions seeded;
  seeded.seed_W = Eigen::Vector3d(1.75, 0.1, 0.5);
  auto radiator = voxelizeObj(seminarRoom(false), "open_room.obj", seeded);
  ASSERT_TRUE(radiator.ok()) << radiator.error().message;
  EXPECT_LT(radiator->stats.interior_voxels, 1000u);
}

TEST(MeshImport, MeshTooLargeForTheResolutionIsRefusedFromItsBounds) {
  // The room in millimetres read as metres: 1.3e15 voxels. Refused before rasterizing (it used
  // to run for minutes and die with bad_alloc), naming the bounds and the likely unit.
  auto mm = voxelizeObj(seminarRoom(true, 1000.0), "room_mm.obj");
  ASSERT_FALSE(mm.ok());
  const std::string& msg = mm.error().message;
  EXPECT_NE(msg.find((tempDir() / "room_mm.obj").string() + ": bounds 6190 x 8590 x 2990 m need "
                                                            "1.27e+15 voxels"),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("is the mesh in millimetres? use --scale 0.001"), std::string::npos) << msg;
  VoxelizeOptions surface_only;  // no grid needed, but the surface alone is 7.8e10 voxels
  surface_only.fill_interior = false;
  EXPECT_FALSE(voxelizeObj(seminarRoom(true, 1000.0), "room_mm.obj", surface_only).ok());
  VoxelizeOptions scaled;
  scaled.scale_m_per_unit = 0.001;
  auto metres = voxelizeObj(seminarRoom(true, 1000.0), "room_mm.obj", scaled);
  ASSERT_TRUE(metres.ok()) << metres.error().message;
  auto reference = voxelizeObj(seminarRoom(true), "closed_room.obj");
  ASSERT_TRUE(reference.ok());
  EXPECT_EQ(metres->stats.interior_voxels, reference->stats.interior_voxels);
  scaled.scale_m_per_unit = -1.0;
  EXPECT_FALSE(voxelizeObj(seminarRoom(true), "closed_room.obj", scaled).ok());
}

// Issue 14 item 5.4: the result does not depend on where the mesh sits on the grid. A one-layer
// voxelization alone measures every box side as a whole number of voxels (a 2.99 m side at 5 cm
// reads 59 or 60, V -2.5 % to +0.6 % over the offsets); the surface position each voxel keeps
// (the mesh's centroid in it) puts every wall back where it is within its layer.
TEST(MeshImport, BoxVolumeAndAreaWithinOnePercentAtAnyGridOffset) {
  const Eigen::Vector3d size(6.19, 8.59, 2.99);
  const double volume = size.prod(),
               area = 2 * (size.x() * size.y() + size.y() * size.z() + size.x() * size.z());
  for (double offset_m : {0.0, 0.005, 0.0125, 0.025, 0.0375, 0.049}) {
    SCOPED_TRACE(offset_m);
    const Eigen::Vector3d o(offset_m, 0.7 * offset_m, 0.3 * offset_m);
    const Analysis a = analyzeObj(
        objBox(o, o + size, {"concrete", "concrete", "concrete", "concrete", "linoleum", "plywood"},
               1),
        0.05, "offset_box.obj");
    EXPECT_NEAR(a.report.volume.volume_m3, volume, 0.01 * volume);
    EXPECT_NEAR(a.report.surface_area_m2, area, 0.01 * area);
  }
}

TEST(MeshImport, TriangleBoxOverlapIsExact) {
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  EXPECT_TRUE(triangleOverlapsBox(a, b, c, {0.25, 0.25, 0.0}, 0.1));
  EXPECT_FALSE(triangleOverlapsBox(a, b, c, {0.25, 0.25, 0.2}, 0.1));
  // Beyond the hypotenuse x + y = 1, though inside the triangle's bounding box.
  EXPECT_FALSE(triangleOverlapsBox(a, b, c, {0.65, 0.65, 0.0}, 0.1));
  EXPECT_TRUE(triangleOverlapsBox(a, b, c, {0.55, 0.55, 0.0}, 0.1));
  // Half-open: a triangle in the plane z = 0 belongs to the box above it, not the one below.
  EXPECT_TRUE(triangleOverlapsBox(a, b, c, {0.25, 0.25, 0.1}, 0.1));
  EXPECT_FALSE(triangleOverlapsBox(a, b, c, {0.25, 0.25, -0.1}, 0.1));
}

TEST(MeshImport, ObjReaderHandlesIndexFormsAndRejectsBadLines) {
  const fs::path path = tempDir() / "forms.obj";
  writeFile(path,
            "# comment\nmtllib x.mtl\nv 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 0 1 1 "
            "1\nvt 0 0\nvn 0 0 1\n"
            "usemtl thick glass\nf 1/1/1 2/1/1 3//1 -1\n");
  auto mesh = readObj(path);
  ASSERT_TRUE(mesh.ok()) << mesh.error().message;
  EXPECT_EQ(mesh->vertices.size(), 4u);
  EXPECT_EQ(mesh->triangles.size(), 2u);
  EXPECT_EQ(mesh->material_names[mesh->triangles[0].material], "thick glass");
  ASSERT_EQ(mesh->colors.size(), 4u);
  EXPECT_EQ(mesh->colors[0], (Rgb8{255, 0, 0}));
  EXPECT_EQ(mesh->triangles[1].vertices, (std::array<std::uint32_t, 3>{0, 2, 3}));

  const std::pair<std::string, std::string> bad[] = {
      {"v 0 0 nan\n", "line 1: 'nan' is not a finite number"},
      {"v 0 0 0\nv 1 0 0\nf 1 2 7\n", "line 3: vertex index 7 is out of range"},
      {"v 0 0 0\nf 1 2\n", "line 2: a face needs at least 3 vertices"},
      {"v 0 0\n", "line 1: 'v' needs x y z"},
      {"v 0 0 0\n", "no faces"}};
  for (const auto& [text, message] : bad) {
    writeFile(path, text);
    auto m = readObj(path);
    ASSERT_FALSE(m.ok()) << text;
    EXPECT_NE(m.error().message.find(message), std::string::npos) << m.error().message;
  }
  EXPECT_FALSE(readMesh(tempDir() / "missing.obj").ok());
  EXPECT_NE(readMesh(tempDir() / "x.stl").error().message.find("unknown mesh format"),
            std::string::npos);
}

TEST(MeshImport, PlyAsciiAndBinaryWithMaterialProperties) {
  const fs::path ascii = tempDir() / "cat.ply";
  writeFile(ascii,
            "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty "
            "float z\n"
            "element face 2\nproperty list uchar int vertex_indices\nproperty uchar "
            "category\nend_header\n"
            "0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2 1\n3 0 2 3 3\n");
  auto a = readPly(ascii);
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_EQ(a->triangles.size(), 2u);
  EXPECT_EQ(a->material_names[a->triangles[0].material], "floor");
  EXPECT_EQ(a->material_names[a->triangles[1].material], "window");

  // Binary little endian with named materials and an extra element to skip.
  std::string bin =
      "ply\nformat binary_little_endian 1.0\ncomment material 0 concrete\ncomment material 1 thick "
      "glass\n"
      "element vertex 3\nproperty double x\nproperty double y\nproperty double z\n"
      "element face 1\nproperty list uchar uint vertex_indices\nproperty int material\n"
      "element extra 1\nproperty float value\nend_header\n";
  const auto put = [&](const auto& v) { bin.append(reinterpret_cast<const char*>(&v), sizeof(v)); };
  for (double v : {0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0}) put(v);
  put(std::uint8_t{3});
  for (std::uint32_t i : {0u, 1u, 2u}) put(i);
  put(std::int32_t{1});
  put(1.5f);
  const fs::path binary = tempDir() / "bin.ply";
  writeFile(binary, bin);
  auto b = readPly(binary);
  ASSERT_TRUE(b.ok()) << b.error().message;
  EXPECT_EQ(b->material_names[b->triangles[0].material], "thick glass");
  EXPECT_DOUBLE_EQ(b->vertices[1].x(), 1.0);

  writeFile(binary, bin.substr(0, bin.size() - 10));
  auto truncated = readPly(binary);
  ASSERT_FALSE(truncated.ok());
  EXPECT_NE(truncated.error().message.find("truncated"), std::string::npos)
      << truncated.error().message;

  writeFile(ascii,
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty "
            "float z\n"
            "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 "
            "0\n3 0 1 2\n");
  auto nomat = readPly(ascii);
  ASSERT_FALSE(nomat.ok());
  EXPECT_NE(nomat.error().message.find("faces carry no material"), std::string::npos);
  writeFile(ascii, "not a ply\n");
  EXPECT_NE(readPly(ascii).error().message.find("not a PLY file"), std::string::npos);
}

}  // namespace
}  // namespace sonomap::exporting
