#include "sonomap/export/mesh_export.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "sonomap/acoustics/occupancy_grid.hpp"
#include "sonomap/core/atomic_file.hpp"

namespace sonomap::exporting {

using acoustics::kFaceDirections;
using acoustics::OccupancyGrid;

std::size_t SurfaceMesh::quadCount() const {
  std::size_t n = 0;
  for (const auto& g : groups) n += g.quads.size();
  return n;
}
std::size_t SurfaceMesh::vertexCount() const {
  std::size_t n = 0;
  for (const auto& g : groups) n += g.positions.size();
  return n;
}

namespace {

struct FaceRecord {
  int u, v;
  std::uint32_t palette;
};

struct PaletteEntry {
  std::uint8_t category;
  Rgb8 color;
  float confidence;
};

std::uint64_t paletteKey(std::uint8_t category, const Rgb8& c, std::uint32_t confidence_level) {
  return (static_cast<std::uint64_t>(confidence_level) << 32) |
         (static_cast<std::uint64_t>(category) << 24) | (static_cast<std::uint64_t>(c.r) << 16) |
         (static_cast<std::uint64_t>(c.g) << 8) | c.b;
}

}  // namespace

Expected<SurfaceMesh> extractSurfaceMesh(const map::VoxelMap& map,
                                         const acoustics::MaterialAssignment& assignment,
                                         const SurfaceMeshOptions& options) {
  auto built = OccupancyGrid::build(map);
  if (!built) return makeError("mesh export: {}", built.error().message);
  const OccupancyGrid& g = *built;
  const double res = g.resolution_m();
  const std::array<int, 3> dims = {g.nx(), g.ny(), g.nz()};
  const int max_dim = std::max({dims[0], dims[1], dims[2]});

  if (!(options.confidence_step >= 0.0f && options.confidence_step <= 1.0f))
    return makeError("mesh export: confidence step {} must be in [0, 1]", options.confidence_step);
  std::vector<PaletteEntry> palette;
  std::unordered_map<std::uint64_t, std::uint32_t> palette_ids;
  std::vector<std::vector<FaceRecord>> buckets(static_cast<std::size_t>(6 * max_dim));
  SurfaceMesh mesh;
  mesh.resolution_m = res;
  std::array<std::ptrdiff_t, 6> face_stride{};
  for (int f = 0; f < 6; ++f)
    face_stride[f] = g.stride(kFaceDirections[f][0], kFaceDirections[f][1], kFaceDirections[f][2]);

  for (std::size_t i = 0; i < g.size(); ++i) {
    if (!g.occupied(i)) continue;
    std::uint8_t mask = 0;
    for (int f = 0; f < 6; ++f) {
      const auto s =
          g.state(static_cast<std::size_t>(static_cast<std::ptrdiff_t>(i) + face_stride[f]));
      if (s == OccupancyGrid::kFree ||
          (s == OccupancyGrid::kUnknown && options.faces_toward_unknown)) {
        mask |= static_cast<std::uint8_t>(1u << f);
      }
    }
    if (!mask) continue;
    const std::uint8_t category = g.category(i);
    Rgb8 color = categoryColor(category);
    std::uint32_t confidence_level = 0;
    if (options.vertex_colors || options.confidence_step > 0.0f) {
      const auto view = map.voxel(g.keyOf(i));
      if (options.vertex_colors && view && view->attributes && view->attributes->color_count > 0)
        color = view->color();
      if (options.confidence_step > 0.0f && view)
        confidence_level =
            static_cast<std::uint32_t>(std::lround(view->confidence() / options.confidence_step));
    }
    const std::uint64_t key = paletteKey(category, color, confidence_level);
    auto [it, inserted] = palette_ids.try_emplace(key, static_cast<std::uint32_t>(palette.size()));
    if (inserted)
      palette.push_back(
          {category, color,
           std::min(1.0f, static_cast<float>(confidence_level) * options.confidence_step)});
    const auto cell = g.cellOf(i);
    for (int f = 0; f < 6; ++f) {
      if (!(mask & (1u << f))) continue;
      const int axis = f / 2, u = (axis + 1) % 3, v = (axis + 2) % 3;
      buckets[static_cast<std::size_t>(f * max_dim + cell[axis])].push_back(
          {cell[u], cell[v], it->second});
      ++mesh.voxel_faces;
    }
  }

  // Groups by category, unknown last.
  std::array<int, kNumCategories + 1> group_of{};
  group_of.fill(-1);
  const auto groupFor = [&](std::uint8_t category) -> SurfaceMesh::Group& {
    const int slot = category < kNumCategories ? category : kNumCategories;
    if (group_of[slot] < 0) {
      group_of[slot] = static_cast<int>(mesh.groups.size());
      SurfaceMesh::Group grp;
      grp.category = category < kNumCategories ? category : kUnknownLabel;
      grp.material = category < kNumCategories ? assignment.material_names[category] : "unknown";
      mesh.groups.push_back(std::move(grp));
    }
    return mesh.groups[group_of[slot]];
  };

  const Eigen::Vector3d origin_m(g.origin().x * res, g.origin().y * res, g.origin().z * res);
  std::vector<std::int64_t> mask2d;
  for (int f = 0; f < 6; ++f) {
    const int axis = f / 2, ua = (axis + 1) % 3, va = (axis + 2) % 3;
    const bool positive = f % 2 == 1;
    Eigen::Vector3f normal = Eigen::Vector3f::Zero();
    normal[axis] = positive ? 1.0f : -1.0f;
    for (int slice = 0; slice < dims[axis]; ++slice) {
      const auto& faces = buckets[static_cast<std::size_t>(f * max_dim + slice)];
      if (faces.empty()) continue;
      int u_lo = faces[0].u, u_hi = faces[0].u, v_lo = faces[0].v, v_hi = faces[0].v;
      for (const auto& r : faces) {
        u_lo = std::min(u_lo, r.u);
        u_hi = std::max(u_hi, r.u);
        v_lo = std::min(v_lo, r.v);
        v_hi = std::max(v_hi, r.v);
      }
      const int W = u_hi - u_lo + 1, H = v_hi - v_lo + 1;
      mask2d.assign(static_cast<std::size_t>(W) * H, -1);
      for (const auto& r : faces)
        mask2d[static_cast<std::size_t>(r.v - v_lo) * W + (r.u - u_lo)] = r.palette;
      const double plane = (slice + (positive ? 1 : 0)) * res + origin_m[axis];
      for (int y = 0; y < H; ++y) {
        for (int x = 0; x < W; ++x) {
          const std::int64_t id = mask2d[static_cast<std::size_t>(y) * W + x];
          if (id < 0) continue;
          int w = 1, h = 1;
          if (options.greedy) {
            while (x + w < W && mask2d[static_cast<std::size_t>(y) * W + x + w] == id) ++w;
            for (bool grow = true; grow && y + h < H;) {
              for (int k = 0; k < w; ++k) {
                if (mask2d[static_cast<std::size_t>(y + h) * W + x + k] != id) {
                  grow = false;
                  break;
                }
              }
              if (grow) ++h;
            }
          }
          for (int yy = y; yy < y + h; ++yy)
            for (int xx = x; xx < x + w; ++xx) mask2d[static_cast<std::size_t>(yy) * W + xx] = -1;
          const auto& [category, color, confidence] = palette[static_cast<std::size_t>(id)];
          SurfaceMesh::Group& grp = groupFor(category);
          const double u0 = (u_lo + x) * res + origin_m[ua], u1 = u0 + w * res;
          const double v0 = (v_lo + y) * res + origin_m[va], v1 = v0 + h * res;
          const auto corner = [&](double uu, double vv) {
            Eigen::Vector3f p;
            p[axis] = static_cast<float>(plane);
            p[ua] = static_cast<float>(uu);
            p[va] = static_cast<float>(vv);
            return p;
          };
          const auto base = static_cast<std::uint32_t>(grp.positions.size());
          grp.positions.push_back(corner(u0, v0));
          grp.positions.push_back(corner(u1, v0));
          grp.positions.push_back(corner(u1, v1));
          grp.positions.push_back(corner(u0, v1));
          for (int k = 0; k < 4; ++k) {
            grp.normals.push_back(normal);
            grp.colors.push_back(color);
            grp.confidences.push_back(confidence);
          }
          // (u, v, axis) is right-handed, so u0v0 -> u1v0 -> u1v1 turns counter-clockwise about
          // +axis.
          if (positive) {
            grp.quads.push_back({base, base + 1, base + 2, base + 3});
          } else {
            grp.quads.push_back({base, base + 3, base + 2, base + 1});
          }
          grp.area_m2 += w * h * res * res;
          grp.confidence_area_m2 += w * h * res * res * confidence;
        }
      }
    }
  }
  std::sort(mesh.groups.begin(), mesh.groups.end(),
            [](const SurfaceMesh::Group& a, const SurfaceMesh::Group& b) {
              return a.category < b.category;
            });
  if (mesh.groups.empty())
    return makeError("mesh export: the map has no occupied voxel with a non-occupied neighbour");
  return mesh;
}

std::string objMaterialName(const std::string& material) {
  std::string out;
  for (char c : material) {
    const bool ok = std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
    out.push_back(ok ? c : '_');
  }
  return out.empty() ? "unnamed" : out;
}

namespace {

nlohmann::json bandArray(const std::array<double, acoustics::kNumOctaveBands>& v, bool& any) {
  nlohmann::json a = nlohmann::json::array();
  any = false;
  for (double x : v) {
    if (std::isnan(x)) {
      a.push_back(nullptr);
    } else {
      a.push_back(x);
      any = true;
    }
  }
  return a;
}

// {material, category, absorption: {bands_hz, coefficients}, ...} of a group.
nlohmann::json materialJson(const SurfaceMesh::Group& grp, const acoustics::MaterialDatabase& db) {
  nlohmann::json j;
  j["material"] = grp.material;
  j["category"] = std::string(categoryName(grp.category));
  j["area_m2"] = grp.area_m2;
  j["mean_confidence"] = grp.area_m2 > 0.0 ? grp.confidence_area_m2 / grp.area_m2 : 0.0;
  const acoustics::Material* m = db.find(grp.material);
  if (m) {
    bool any = false;
    j["absorption"] = {{"bands_hz", acoustics::kOctaveBands_hz},
                       {"coefficients", bandArray(m->absorption, any)}};
    const auto scattering = bandArray(m->scattering, any);
    if (any)
      j["scattering"] = {{"bands_hz", acoustics::kOctaveBands_hz}, {"coefficients", scattering}};
    j["source"] = db.sourceCitation(m->source);
    j["source_entry"] = m->source_entry;
  } else {
    j["absorption"] = nullptr;  // unknown material: the simulator's default applies
  }
  return j;
}

Status writeText(const std::filesystem::path& path, const std::string& text) {
  return writeFileAtomically(path, [&](std::ostream& out) -> Status {
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    if (!out) return makeError("{}: write error", path.string());
    return {};
  });
}

std::string base64(const std::string& bytes) {
  static constexpr char kTable[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const std::uint32_t n = (static_cast<std::uint8_t>(bytes[i]) << 16) |
                            (static_cast<std::uint8_t>(bytes[i + 1]) << 8) |
                            static_cast<std::uint8_t>(bytes[i + 2]);
    out += {kTable[(n >> 18) & 63], kTable[(n >> 12) & 63], kTable[(n >> 6) & 63], kTable[n & 63]};
  }
  if (i + 1 == bytes.size()) {
    const std::uint32_t n = static_cast<std::uint8_t>(bytes[i]) << 16;
    out += {kTable[(n >> 18) & 63], kTable[(n >> 12) & 63], '=', '='};
  } else if (i + 2 == bytes.size()) {
    const std::uint32_t n = (static_cast<std::uint8_t>(bytes[i]) << 16) |
                            (static_cast<std::uint8_t>(bytes[i + 1]) << 8);
    out += {kTable[(n >> 18) & 63], kTable[(n >> 12) & 63], kTable[(n >> 6) & 63], '='};
  }
  return out;
}

template <typename T>
void append(std::string& buffer, const T* data, std::size_t count) {
  buffer.append(reinterpret_cast<const char*>(data), count * sizeof(T));
}

}  // namespace

Status writeObj(const SurfaceMesh& mesh, const acoustics::MaterialDatabase& database,
                const std::filesystem::path& path) {
  const std::filesystem::path mtl = std::filesystem::path(path).replace_extension(".mtl");
  const std::filesystem::path sidecar =
      std::filesystem::path(path).replace_extension(".materials.json");
  std::string obj = fmt::format(
      "# sonomap surface mesh: {} quads from {} voxel faces at {} m\n# absorption per band: "
      "{}\nmtllib {}\n",
      mesh.quadCount(), mesh.voxel_faces, mesh.resolution_m, sidecar.filename().string(),
      mtl.filename().string());
  for (const auto& d : kFaceDirections) obj += fmt::format("vn {} {} {}\n", d[0], d[1], d[2]);
  std::string mtl_text =
      "# sonomap materials; absorption coefficients per octave band are in the .materials.json "
      "sidecar\n";
  nlohmann::json side;
  side["format"] = "sonomap-acoustic-materials";
  side["bands_hz"] = acoustics::kOctaveBands_hz;
  side["materials"] = nlohmann::json::array();
  std::size_t vertex_base = 1;
  for (const auto& grp : mesh.groups) {
    const std::string name = objMaterialName(grp.material);
    obj += fmt::format("o {}\nusemtl {}\n", name, name);
    for (std::size_t k = 0; k < grp.positions.size(); ++k) {
      const auto& p = grp.positions[k];
      const auto& c = grp.colors[k];
      obj += fmt::format("v {} {} {} {:.4f} {:.4f} {:.4f}\n", p.x(), p.y(), p.z(), c.r / 255.0,
                         c.g / 255.0, c.b / 255.0);
    }
    for (const auto& q : grp.quads) {
      const Eigen::Vector3f& n = grp.normals[q[0]];
      int ni = 1;
      for (int d = 0; d < 6; ++d) {
        if (n.x() == kFaceDirections[d][0] && n.y() == kFaceDirections[d][1] &&
            n.z() == kFaceDirections[d][2])
          ni = d + 1;
      }
      obj += fmt::format("f {}//{} {}//{} {}//{} {}//{}\n", q[0] + vertex_base, ni,
                         q[1] + vertex_base, ni, q[2] + vertex_base, ni, q[3] + vertex_base, ni);
    }
    vertex_base += grp.positions.size();
    const Rgb8 kd = categoryColor(grp.category);
    mtl_text += fmt::format(
        "newmtl {}\n# material '{}', category {}\nKa 0 0 0\nKd {:.4f} {:.4f} {:.4f}\nKs 0 0 0\nd "
        "1\nillum 1\n\n",
        name, grp.material, categoryName(grp.category), kd.r / 255.0, kd.g / 255.0, kd.b / 255.0);
    nlohmann::json m = materialJson(grp, database);
    m["obj_material"] = name;
    side["materials"].push_back(m);
  }
  if (Status s = writeText(path, obj); !s) return s;
  if (Status s = writeText(mtl, mtl_text); !s) return s;
  return writeText(sidecar, side.dump(2) + "\n");
}

Status writeGltf(const SurfaceMesh& mesh, const acoustics::MaterialDatabase& database,
                 const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  const bool binary = ext == ".glb";
  std::string buffer;
  nlohmann::json j;
  j["asset"] = {{"version", "2.0"}, {"generator", "sonomap"}};
  j["scene"] = 0;
  j["scenes"] = {{{"nodes", {0}}, {"name", "sonomap"}}};
  // Map frame is Z-up; glTF is Y-up: rotate -90 deg about X at the root.
  const double s = std::sqrt(0.5);
  j["nodes"] = {{{"mesh", 0}, {"name", "surfaces"}, {"rotation", {-s, 0.0, 0.0, s}}}};
  nlohmann::json primitives = nlohmann::json::array(), materials = nlohmann::json::array(),
                 accessors = nlohmann::json::array(), views = nlohmann::json::array();
  const auto addView = [&](const std::string& bytes, int target) {
    while (buffer.size() % 4) buffer.push_back('\0');
    views.push_back({{"buffer", 0},
                     {"byteOffset", buffer.size()},
                     {"byteLength", bytes.size()},
                     {"target", target}});
    buffer += bytes;
    return views.size() - 1;
  };
  for (const auto& grp : mesh.groups) {
    const std::size_t nv = grp.positions.size();
    std::string pos, nor, col, conf, idx;
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max()), hi = -lo;
    for (std::size_t k = 0; k < nv; ++k) {
      const float p[3] = {grp.positions[k].x(), grp.positions[k].y(), grp.positions[k].z()};
      const float n[3] = {grp.normals[k].x(), grp.normals[k].y(), grp.normals[k].z()};
      const float c[3] = {grp.colors[k].r / 255.0f, grp.colors[k].g / 255.0f,
                          grp.colors[k].b / 255.0f};
      append(pos, p, 3);
      append(nor, n, 3);
      append(col, c, 3);
      const float confidence = k < grp.confidences.size() ? grp.confidences[k] : 0.0f;
      append(conf, &confidence, 1);
      lo = lo.cwiseMin(grp.positions[k]);
      hi = hi.cwiseMax(grp.positions[k]);
    }
    for (const auto& q : grp.quads) {
      const std::uint32_t tri[6] = {q[0], q[1], q[2], q[0], q[2], q[3]};
      append(idx, tri, 6);
    }
    const std::size_t base = accessors.size();
    accessors.push_back({{"bufferView", addView(pos, 34962)},
                         {"componentType", 5126},
                         {"count", nv},
                         {"type", "VEC3"},
                         {"min", {lo.x(), lo.y(), lo.z()}},
                         {"max", {hi.x(), hi.y(), hi.z()}}});
    accessors.push_back({{"bufferView", addView(nor, 34962)},
                         {"componentType", 5126},
                         {"count", nv},
                         {"type", "VEC3"}});
    accessors.push_back({{"bufferView", addView(col, 34962)},
                         {"componentType", 5126},
                         {"count", nv},
                         {"type", "VEC3"}});
    accessors.push_back({{"bufferView", addView(conf, 34962)},
                         {"componentType", 5126},
                         {"count", nv},
                         {"type", "SCALAR"}});
    accessors.push_back({{"bufferView", addView(idx, 34963)},
                         {"componentType", 5125},
                         {"count", grp.quads.size() * 6},
                         {"type", "SCALAR"},
                         {"min", {0}},
                         {"max", {nv > 0 ? nv - 1 : 0}}});
    const Rgb8 base_color = categoryColor(grp.category);
    materials.push_back(
        {{"name", grp.material},
         {"pbrMetallicRoughness",
          {{"baseColorFactor",
            {base_color.r / 255.0, base_color.g / 255.0, base_color.b / 255.0, 1.0}},
           {"metallicFactor", 0.0},
           {"roughnessFactor", 1.0}}},
         {"extras", materialJson(grp, database)}});
    primitives.push_back({{"attributes",
                           {{"POSITION", base},
                            {"NORMAL", base + 1},
                            {"COLOR_0", base + 2},
                            {"_CONFIDENCE", base + 3}}},
                          {"indices", base + 4},
                          {"material", materials.size() - 1},
                          {"mode", 4},
                          {"extras",
                           {{"material", grp.material},
                            {"category", std::string(categoryName(grp.category))},
                            {"category_id", grp.category}}}});
  }
  while (buffer.size() % 4) buffer.push_back('\0');
  j["meshes"] = {{{"name", "sonomap surfaces"}, {"primitives", primitives}}};
  j["materials"] = materials;
  j["accessors"] = accessors;
  j["bufferViews"] = views;
  if (binary) {
    j["buffers"] = {{{"byteLength", buffer.size()}}};
  } else {
    j["buffers"] = {{{"byteLength", buffer.size()},
                     {"uri", "data:application/octet-stream;base64," + base64(buffer)}}};
  }
  j["extras"] = {{"bands_hz", acoustics::kOctaveBands_hz},
                 {"resolution_m", mesh.resolution_m},
                 {"up_axis_source", "Z"}};
  std::string json_text = j.dump();
  if (!binary) return writeText(path, json_text + "\n");
  while (json_text.size() % 4) json_text.push_back(' ');
  std::string glb;
  const auto u32 = [&](std::uint32_t v) { append(glb, &v, 1); };
  u32(0x46546C67u);  // "glTF"
  u32(2);
  u32(static_cast<std::uint32_t>(12 + 8 + json_text.size() + 8 + buffer.size()));
  u32(static_cast<std::uint32_t>(json_text.size()));
  u32(0x4E4F534Au);  // "JSON"
  glb += json_text;
  u32(static_cast<std::uint32_t>(buffer.size()));
  u32(0x004E4942u);  // "BIN\0"
  glb += buffer;
  return writeText(path, glb);
}

Status writeSurfaceMesh(const SurfaceMesh& mesh, const acoustics::MaterialDatabase& database,
                        const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".obj") return writeObj(mesh, database, path);
  if (ext == ".gltf" || ext == ".glb") return writeGltf(mesh, database, path);
  return makeError("{}: unknown mesh format '{}' (expected .obj, .gltf or .glb)", path.string(),
                   ext);
}

}  // namespace sonomap::exporting
