// Surface meshes: greedy merging, OBJ + MTL + sidecar, glTF / GLB structure.

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <Eigen/Geometry>

#include "sonomap/export/mesh_export.hpp"
#include "unit/acoustics/synthetic_rooms.hpp"

namespace sonomap::exporting {
namespace {

namespace fs = std::filesystem;

fs::path tempDir() {
  const fs::path dir =
      fs::temp_directory_path() / ("sonomap_mesh_export_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}
std::string readAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string decodeBase64(const std::string& s) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    return c == '+' ? 62 : c == '/' ? 63 : -1;
  };
  std::string out;
  int bits = 0, acc = 0;
  for (char c : s) {
    const int v = value(c);
    if (v < 0) continue;
    acc = (acc << 6) | v;
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((acc >> bits) & 0xFF));
    }
  }
  return out;
}

const acoustics::MaterialDatabase& db() {
  static const auto d = acoustics::MaterialDatabase::loadDefault();
  return *d;
}

map::VoxelMap shoebox() {
  test::ShoeboxSpec s;
  s.nx = 40;
  s.ny = 30;
  s.nz = 20;
  return test::makeShoebox(s);
}

TEST(MeshExport, GreedyMergesARoomIntoOneQuadPerSide) {
  SurfaceMeshOptions o;
  o.faces_toward_unknown = false;  // only the room's inside
  auto mesh = extractSurfaceMesh(shoebox(), acoustics::MaterialAssignment::paperDefault(), o);
  ASSERT_TRUE(mesh.ok()) << mesh.error().message;
  EXPECT_EQ(mesh->voxel_faces, static_cast<std::size_t>(2 * (40 * 30 + 30 * 20 + 40 * 20)));
  EXPECT_EQ(mesh->quadCount(), 6u);
  ASSERT_EQ(mesh->groups.size(), 3u);
  EXPECT_EQ(mesh->groups[0].material, "concrete");
  EXPECT_EQ(mesh->groups[0].quads.size(), 4u);
  EXPECT_NEAR(mesh->groups[1].area_m2, 40 * 30 * 0.05 * 0.05, 1e-9);  // floor
  // Quads face into the room: the floor's normal is +z, and its winding agrees.
  const auto& floor = mesh->groups[1];
  const auto& q = floor.quads[0];
  const Eigen::Vector3f n = (floor.positions[q[1]] - floor.positions[q[0]])
                                .cross(floor.positions[q[2]] - floor.positions[q[0]]);
  EXPECT_GT(n.z(), 0.0f);
  EXPECT_EQ(floor.normals[q[0]], Eigen::Vector3f(0, 0, 1));
  EXPECT_FLOAT_EQ(floor.positions[q[0]].z(), 0.0f);  // the top of the floor layer

  o.greedy = false;
  auto faces = extractSurfaceMesh(shoebox(), acoustics::MaterialAssignment::paperDefault(), o);
  ASSERT_TRUE(faces.ok());
  EXPECT_EQ(faces->quadCount(), faces->voxel_faces);
}

TEST(MeshExport, ObjMtlAndSidecarCarryNamedMaterialsAndAbsorption) {
  auto mesh = extractSurfaceMesh(shoebox(), acoustics::MaterialAssignment::paperDefault(), {});
  ASSERT_TRUE(mesh.ok());
  const fs::path path = tempDir() / "room.obj";
  ASSERT_TRUE(writeObj(*mesh, db(), path).ok());
  const std::string obj = readAll(path);
  EXPECT_NE(obj.find("mtllib room.mtl"), std::string::npos);
  EXPECT_NE(obj.find("usemtl concrete"), std::string::npos);
  std::size_t v = 0, f = 0;
  std::istringstream lines(obj);
  std::string line;
  while (std::getline(lines, line)) {
    v += line.rfind("v ", 0) == 0;
    f += line.rfind("f ", 0) == 0;
  }
  EXPECT_EQ(v, mesh->vertexCount());
  EXPECT_EQ(f, mesh->quadCount());
  const std::string mtl = readAll(tempDir() / "room.mtl");
  EXPECT_NE(mtl.find("newmtl linoleum"), std::string::npos);
  const auto side = nlohmann::json::parse(readAll(tempDir() / "room.materials.json"));
  ASSERT_EQ(side["materials"].size(), 3u);
  for (const auto& m : side["materials"]) {
    const acoustics::Material* ref = db().find(m["material"].get<std::string>());
    ASSERT_NE(ref, nullptr);
    EXPECT_DOUBLE_EQ(m["absorption"]["coefficients"][1].get<double>(), ref->absorption[1]);
    EXPECT_EQ(m["absorption"]["bands_hz"].size(), 8u);
  }
  // Names with spaces become OBJ-safe.
  EXPECT_EQ(objMaterialName("thick glass"), "thick_glass");
}

// Structural glTF checks: accessors within their views, views within the buffer, min/max.
void validateGltf(const nlohmann::json& j, const std::string& bin) {
  ASSERT_EQ(j["asset"]["version"], "2.0");
  ASSERT_EQ(j["buffers"].size(), 1u);
  ASSERT_EQ(j["buffers"][0]["byteLength"].get<std::size_t>(), bin.size());
  for (const auto& view : j["bufferViews"]) {
    EXPECT_EQ(view["byteOffset"].get<std::size_t>() % 4, 0u);
    EXPECT_LE(view["byteOffset"].get<std::size_t>() + view["byteLength"].get<std::size_t>(),
              bin.size());
  }
  const auto& accessors = j["accessors"];
  for (const auto& a : accessors) {
    const auto& view = j["bufferViews"][a["bufferView"].get<std::size_t>()];
    const std::size_t comps = a["type"] == "VEC3" ? 3 : 1;
    const std::size_t bytes = a["count"].get<std::size_t>() * comps * 4;
    EXPECT_EQ(bytes, view["byteLength"].get<std::size_t>());
  }
  const auto& prims = j["meshes"][0]["primitives"];
  ASSERT_EQ(prims.size(), j["materials"].size());
  for (const auto& p : prims) {
    const auto& pos = accessors[p["attributes"]["POSITION"].get<std::size_t>()];
    ASSERT_TRUE(pos.contains("min") && pos.contains("max"));
    const auto& view = j["bufferViews"][pos["bufferView"].get<std::size_t>()];
    const std::size_t n = pos["count"].get<std::size_t>();
    std::vector<float> xyz(n * 3);
    std::memcpy(xyz.data(), bin.data() + view["byteOffset"].get<std::size_t>(), n * 12);
    for (int c = 0; c < 3; ++c) {
      float lo = 1e30f, hi = -1e30f;
      for (std::size_t k = 0; k < n; ++k) {
        lo = std::min(lo, xyz[k * 3 + c]);
        hi = std::max(hi, xyz[k * 3 + c]);
      }
      EXPECT_FLOAT_EQ(pos["min"][c].get<float>(), lo);
      EXPECT_FLOAT_EQ(pos["max"][c].get<float>(), hi);
    }
    EXPECT_EQ(accessors[p["attributes"]["COLOR_0"].get<std::size_t>()]["count"], n);
    EXPECT_EQ(accessors[p["attributes"]["NORMAL"].get<std::size_t>()]["count"], n);
    ASSERT_TRUE(p["attributes"].contains("_CONFIDENCE"));
    const auto& conf = accessors[p["attributes"]["_CONFIDENCE"].get<std::size_t>()];
    EXPECT_EQ(conf["count"], n);
    EXPECT_EQ(conf["type"], "SCALAR");
    const auto& idx = accessors[p["indices"].get<std::size_t>()];
    EXPECT_EQ(idx["componentType"], 5125);
    EXPECT_EQ(idx["count"].get<std::size_t>() % 3, 0u);
    const auto& iview = j["bufferViews"][idx["bufferView"].get<std::size_t>()];
    std::vector<std::uint32_t> indices(idx["count"].get<std::size_t>());
    std::memcpy(indices.data(), bin.data() + iview["byteOffset"].get<std::size_t>(),
                indices.size() * 4);
    for (auto i : indices) ASSERT_LT(i, n);
    const auto& material = j["materials"][p["material"].get<std::size_t>()];
    const auto& extras = material["extras"];
    EXPECT_EQ(material["name"], extras["material"]);
    ASSERT_TRUE(extras.contains("category"));
    ASSERT_EQ(extras["absorption"]["bands_hz"].size(), extras["absorption"]["coefficients"].size());
  }
}

TEST(MeshExport, GltfEmbeddedAndGlbAreStructurallyValid) {
  auto mesh = extractSurfaceMesh(shoebox(), acoustics::MaterialAssignment::paperDefault(), {});
  ASSERT_TRUE(mesh.ok());
  const fs::path gltf = tempDir() / "room.gltf";
  ASSERT_TRUE(writeSurfaceMesh(*mesh, db(), gltf).ok());
  const auto j = nlohmann::json::parse(readAll(gltf));
  const std::string uri = j["buffers"][0]["uri"];
  const std::string prefix = "data:application/octet-stream;base64,";
  ASSERT_EQ(uri.rfind(prefix, 0), 0u);
  validateGltf(j, decodeBase64(uri.substr(prefix.size())));
  EXPECT_EQ(j["materials"][0]["extras"]["material"], "concrete");
  EXPECT_EQ(j["materials"][0]["extras"]["category"], "wall");
  EXPECT_DOUBLE_EQ(j["materials"][0]["extras"]["absorption"]["coefficients"][6].get<double>(),
                   0.05);

  const fs::path glb = tempDir() / "room.glb";
  ASSERT_TRUE(writeSurfaceMesh(*mesh, db(), glb).ok());
  const std::string bytes = readAll(glb);
  ASSERT_GE(bytes.size(), 28u);
  std::uint32_t header[5];
  std::memcpy(header, bytes.data(), 20);
  EXPECT_EQ(header[0], 0x46546C67u);
  EXPECT_EQ(header[1], 2u);
  EXPECT_EQ(header[2], bytes.size());
  EXPECT_EQ(header[4], 0x4E4F534Au);
  const auto jb = nlohmann::json::parse(bytes.substr(20, header[3]));
  std::uint32_t bin_header[2];
  std::memcpy(bin_header, bytes.data() + 20 + header[3], 8);
  EXPECT_EQ(bin_header[1], 0x004E4942u);
  validateGltf(jb, bytes.substr(28 + header[3], bin_header[0]));

  EXPECT_FALSE(writeSurfaceMesh(*mesh, db(), tempDir() / "room.stl").ok());
  EXPECT_FALSE(writeSurfaceMesh(*mesh, db(), "/nonexistent/dir/room.gltf").ok());
}

TEST(MeshExport, VoxelColorsBecomeVertexColors) {
  map::VoxelMap m;
  const Rgb8 red{200, 10, 10};
  m.setLogOdds({0, 0, 0}, m.model().clamp_max);
  m.addObservation({0, 0, 0}, &red, 5);
  auto mesh = extractSurfaceMesh(m, acoustics::MaterialAssignment::paperDefault(), {});
  ASSERT_TRUE(mesh.ok());
  ASSERT_EQ(mesh->groups.size(), 1u);
  EXPECT_EQ(mesh->groups[0].material, "wood");
  EXPECT_EQ(mesh->quadCount(), 6u);  // a lone voxel: 6 faces toward unknown space
  EXPECT_EQ(mesh->groups[0].colors[0], red);
}

TEST(MeshExport, ConfidencePerVertexAndPerMaterial) {
  // Voxel (0,0,0): 3 wall votes and 1 furniture vote (confidence 0.75); voxel (5,0,0): 1 wall vote.
  map::VoxelMap m;
  for (const map::VoxelKey k : {map::VoxelKey{0, 0, 0}, map::VoxelKey{5, 0, 0}})
    m.setLogOdds(k, m.model().clamp_max);
  for (int i = 0; i < 3; ++i) m.addObservation({0, 0, 0}, nullptr, 0);
  m.addObservation({0, 0, 0}, nullptr, 5);
  m.addObservation({5, 0, 0}, nullptr, 0);
  auto mesh = extractSurfaceMesh(m, acoustics::MaterialAssignment::paperDefault(), {});
  ASSERT_TRUE(mesh.ok()) << mesh.error().message;
  ASSERT_EQ(mesh->groups.size(), 1u);
  const auto& grp = mesh->groups[0];
  ASSERT_EQ(grp.confidences.size(), grp.positions.size());
  std::size_t low = 0, high = 0;
  for (std::size_t k = 0; k < grp.positions.size(); ++k) {
    const float expected = grp.positions[k].x() < 0.1f ? 0.75f : 1.0f;
    EXPECT_FLOAT_EQ(grp.confidences[k], expected) << "vertex " << k;
    (expected < 1.0f ? low : high) += 1;
  }
  EXPECT_EQ(low, 24u);  // 6 faces x 4 vertices each; the two voxels never merge
  EXPECT_EQ(high, 24u);
  EXPECT_NEAR(grp.confidence_area_m2 / grp.area_m2, 0.875, 1e-6);

  const fs::path glb = tempDir() / "confidence.glb";
  ASSERT_TRUE(writeSurfaceMesh(*mesh, db(), glb).ok());
  const std::string bytes = readAll(glb);
  std::uint32_t header[5];
  std::memcpy(header, bytes.data(), 20);
  const auto j = nlohmann::json::parse(bytes.substr(20, header[3]));
  const std::string bin = bytes.substr(28 + header[3]);
  validateGltf(j, bin);
  const auto& prim = j["meshes"][0]["primitives"][0];
  const auto& acc = j["accessors"][prim["attributes"]["_CONFIDENCE"].get<std::size_t>()];
  const auto& view = j["bufferViews"][acc["bufferView"].get<std::size_t>()];
  std::vector<float> values(acc["count"].get<std::size_t>());
  std::memcpy(values.data(), bin.data() + view["byteOffset"].get<std::size_t>(), values.size() * 4);
  EXPECT_EQ(values, grp.confidences);
  EXPECT_NEAR(j["materials"][0]["extras"]["mean_confidence"].get<double>(), 0.875, 1e-6);
  EXPECT_EQ(prim["extras"]["category_id"], 0);

  // Step 0: no confidence, the same faces.
  SurfaceMeshOptions o;
  o.confidence_step = 0.0f;
  auto plain = extractSurfaceMesh(m, acoustics::MaterialAssignment::paperDefault(), o);
  ASSERT_TRUE(plain.ok());
  EXPECT_EQ(plain->quadCount(), mesh->quadCount());
  for (float c : plain->groups[0].confidences) EXPECT_EQ(c, 0.0f);
  o.confidence_step = 2.0f;
  EXPECT_FALSE(extractSurfaceMesh(m, acoustics::MaterialAssignment::paperDefault(), o).ok());
}

}  // namespace
}  // namespace sonomap::exporting
