#include "sonomap/export/mesh_io.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <system_error>

namespace sonomap::exporting {

namespace {

Expected<std::string> readWhole(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return makeError("{}: file not found", path.string());
  if (!std::filesystem::is_regular_file(path, ec))
    return makeError("{}: not a regular file", path.string());
  std::ifstream in(path, std::ios::binary);
  if (!in) return makeError("{}: cannot open the file", path.string());
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return makeError("{}: read error", path.string());
  std::string text = std::move(ss).str();
  if (text.empty()) return makeError("{}: file is empty", path.string());
  return text;
}

/// An integral value that fits a 32-bit integer (face materials and categories; binary PLY can
/// store them as floats, NaN included).
bool isSmallInteger(double v) {
  return v >= -2147483648.0 && v <= 2147483647.0 && v == std::floor(v);
}

/// A PLY color channel as a byte; NaN (binary float colors) becomes 0.
std::uint8_t colorByte(double v) {
  return std::isnan(v) ? 0 : static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0));
}

std::vector<std::string_view> splitWords(std::string_view line) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    const std::size_t start = i;
    while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i > start) words.push_back(line.substr(start, i - start));
  }
  return words;
}

bool parseDouble(std::string_view s, double& out) {
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && end == s.data() + s.size() && std::isfinite(out);
}
bool parseLong(std::string_view s, long& out) {
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && end == s.data() + s.size();
}

std::uint32_t materialIndex(TriangleMesh& mesh, const std::string& name,
                            const std::string& origin) {
  for (std::size_t i = 0; i < mesh.material_names.size(); ++i) {
    if (mesh.material_names[i] == name) return static_cast<std::uint32_t>(i);
  }
  mesh.material_names.push_back(name);
  mesh.material_origins.push_back(origin);
  return static_cast<std::uint32_t>(mesh.material_names.size() - 1);
}

std::uint8_t toByte(double c) {
  // OBJ vertex colors are 0..1 floats; values above 1 are taken as 0..255.
  const double v = c > 1.0 ? c : c * 255.0;
  return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
}

}  // namespace

Expected<TriangleMesh> readObj(const std::filesystem::path& path) {
  auto text = readWhole(path);
  if (!text) return text.error();
  return parseObj(*text, path.string());
}

Expected<TriangleMesh> parseObj(std::string_view text, const std::string& source) {
  TriangleMesh mesh;
  mesh.source = source;
  std::uint32_t current = materialIndex(mesh, "", source + ": (faces before any usemtl)");
  bool any_color = false;
  std::size_t line_no = 0;
  std::string_view rest(text);
  std::vector<std::uint32_t> polygon;
  while (!rest.empty()) {
    const std::size_t nl = rest.find('\n');
    std::string_view line = rest.substr(0, nl);
    rest = nl == std::string_view::npos ? std::string_view() : rest.substr(nl + 1);
    ++line_no;
    if (const auto hash = line.find('#'); hash != std::string_view::npos)
      line = line.substr(0, hash);
    const auto w = splitWords(line);
    if (w.empty()) continue;
    const auto where = [&] { return fmt::format("{}: line {}", mesh.source, line_no); };
    if (w[0] == "v") {
      if (w.size() != 4 && w.size() != 7) return makeError("{}: 'v' needs x y z [r g b]", where());
      double c[6] = {0, 0, 0, 0, 0, 0};
      for (std::size_t i = 1; i < w.size(); ++i) {
        if (!parseDouble(w[i], c[i - 1]))
          return makeError("{}: '{}' is not a finite number", where(), w[i]);
      }
      mesh.vertices.emplace_back(c[0], c[1], c[2]);
      if (w.size() == 7) {
        any_color = true;
        mesh.colors.resize(mesh.vertices.size() - 1);
        mesh.colors.push_back({toByte(c[3]), toByte(c[4]), toByte(c[5])});
      }
    } else if (w[0] == "f") {
      if (w.size() < 4) return makeError("{}: a face needs at least 3 vertices", where());
      polygon.clear();
      for (std::size_t i = 1; i < w.size(); ++i) {
        const std::string_view index_text = w[i].substr(0, w[i].find('/'));
        long index = 0;
        if (!parseLong(index_text, index) || index == 0) {
          return makeError("{}: '{}' is not a vertex index", where(), w[i]);
        }
        const long n = static_cast<long>(mesh.vertices.size());
        const long resolved = index > 0 ? index - 1 : n + index;
        if (resolved < 0 || resolved >= n) {
          return makeError("{}: vertex index {} is out of range (only {} vertices so far)", where(),
                           index, n);
        }
        polygon.push_back(static_cast<std::uint32_t>(resolved));
      }
      for (std::size_t i = 1; i + 1 < polygon.size(); ++i) {
        mesh.triangles.push_back({{polygon[0], polygon[i], polygon[i + 1]}, current});
      }
    } else if (w[0] == "usemtl") {
      if (w.size() < 2) return makeError("{}: 'usemtl' without a material name", where());
      // Material names may contain spaces ("thick glass"): everything after the keyword.
      const std::size_t start = line.find(w[1]);
      std::string name(line.substr(start));
      while (!name.empty() && std::isspace(static_cast<unsigned char>(name.back())))
        name.pop_back();
      current = materialIndex(mesh, name, where());
    }
  }
  if (any_color) mesh.colors.resize(mesh.vertices.size());
  if (mesh.triangles.empty()) return makeError("{}: no faces", mesh.source);
  return mesh;
}

namespace {

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

bool plyTypeOf(std::string_view name, PlyType& t) {
  static const std::pair<std::string_view, PlyType> kTypes[] = {
      {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},    {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},  {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},    {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  for (const auto& [n, v] : kTypes) {
    if (n == name) {
      t = v;
      return true;
    }
  }
  return false;
}
std::size_t plySize(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 1;
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
};
struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> properties;
};

// Reads values from the body, ascii or binary, tracking the position for errors.
class PlyReader {
 public:
  PlyReader(std::string_view body, int format, std::string source, std::size_t first_line)
      : body_(body), format_(format), source_(std::move(source)), line_(first_line) {}

  Expected<double> read(PlyType t) {
    if (format_ == 0) return readAscii();
    const std::size_t n = plySize(t);
    if (pos_ + n > body_.size()) {
      return makeError("{}: byte {}: the file is truncated (expected more element data)", source_,
                       header_bytes_ + pos_);
    }
    unsigned char b[8];
    std::memcpy(b, body_.data() + pos_, n);
    pos_ += n;
    const bool little = format_ == 1;
    if (little != (std::endian::native == std::endian::little)) std::reverse(b, b + n);
    switch (t) {
      case PlyType::kInt8:
        return static_cast<double>(static_cast<std::int8_t>(b[0]));
      case PlyType::kUint8:
        return static_cast<double>(b[0]);
      case PlyType::kInt16:
        return static_cast<double>(load<std::int16_t>(b));
      case PlyType::kUint16:
        return static_cast<double>(load<std::uint16_t>(b));
      case PlyType::kInt32:
        return static_cast<double>(load<std::int32_t>(b));
      case PlyType::kUint32:
        return static_cast<double>(load<std::uint32_t>(b));
      case PlyType::kFloat32:
        return static_cast<double>(load<float>(b));
      case PlyType::kFloat64:
        return load<double>(b);
    }
    return 0.0;
  }
  void setHeaderBytes(std::size_t n) { header_bytes_ = n; }
  [[nodiscard]] std::string where() const {
    return format_ == 0 ? fmt::format("{}: line {}", source_, line_)
                        : fmt::format("{}: byte {}", source_, header_bytes_ + pos_);
  }

 private:
  template <typename T>
  static T load(const unsigned char* b) {
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
  }
  Expected<double> readAscii() {
    while (pos_ < body_.size() && std::isspace(static_cast<unsigned char>(body_[pos_]))) {
      if (body_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= body_.size())
      return makeError("{}: line {}: the file is truncated (expected more element data)", source_,
                       line_);
    const std::size_t start = pos_;
    while (pos_ < body_.size() && !std::isspace(static_cast<unsigned char>(body_[pos_]))) ++pos_;
    double v = 0;
    if (!parseDouble(body_.substr(start, pos_ - start), v)) {
      return makeError("{}: line {}: '{}' is not a number", source_, line_,
                       body_.substr(start, pos_ - start));
    }
    return v;
  }

  std::string_view body_;
  int format_;  // 0 ascii, 1 little endian, 2 big endian
  std::string source_;
  std::size_t line_;
  std::size_t pos_ = 0;
  std::size_t header_bytes_ = 0;
};

}  // namespace

Expected<TriangleMesh> readPly(const std::filesystem::path& path) {
  auto text = readWhole(path);
  if (!text) return text.error();
  return parsePly(*text, path.string());
}

Expected<TriangleMesh> parsePly(std::string_view all, const std::string& source) {
  std::size_t pos = 0, line_no = 0;
  int format = -1;
  std::vector<PlyElement> elements;
  std::map<long, std::string> comment_names;
  bool end_header = false;
  while (pos < all.size()) {
    const std::size_t nl = all.find('\n', pos);
    if (nl == std::string_view::npos) break;
    std::string_view line = all.substr(pos, nl - pos);
    pos = nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const auto w = splitWords(line);
    const auto where = [&] { return fmt::format("{}: line {}", source, line_no); };
    if (line_no == 1) {
      if (line != "ply") return makeError("{}: line 1: not a PLY file (no 'ply' magic)", source);
      continue;
    }
    if (w.empty()) continue;
    if (w[0] == "format") {
      if (w.size() < 2) return makeError("{}: bad format line", where());
      if (w[1] == "ascii")
        format = 0;
      else if (w[1] == "binary_little_endian")
        format = 1;
      else if (w[1] == "binary_big_endian")
        format = 2;
      else
        return makeError("{}: unknown PLY format '{}'", where(), w[1]);
    } else if (w[0] == "comment" || w[0] == "obj_info") {
      long index = 0;
      if (w.size() >= 4 && w[1] == "material" && parseLong(w[2], index)) {
        const std::size_t start = line.find(w[3], line.find(w[2]) + w[2].size());
        comment_names[index] = std::string(line.substr(start));
      }
    } else if (w[0] == "element") {
      long count = 0;
      if (w.size() != 3 || !parseLong(w[2], count) || count < 0)
        return makeError("{}: bad element line", where());
      // Vertex indices and colors refer to one vertex list: a second one is ambiguous.
      if (w[1] == "vertex" && std::any_of(elements.begin(), elements.end(),
                                          [](const PlyElement& e) { return e.name == "vertex"; }))
        return makeError("{}: a second 'vertex' element", where());
      elements.push_back({std::string(w[1]), static_cast<std::size_t>(count), {}});
    } else if (w[0] == "property") {
      if (elements.empty()) return makeError("{}: property before any element", where());
      PlyProperty p;
      if (w.size() == 5 && w[1] == "list") {
        p.is_list = true;
        if (!plyTypeOf(w[2], p.count_type) || !plyTypeOf(w[3], p.type))
          return makeError("{}: unknown property type", where());
        p.name = std::string(w[4]);
      } else if (w.size() == 3) {
        if (!plyTypeOf(w[1], p.type))
          return makeError("{}: unknown property type '{}'", where(), w[1]);
        p.name = std::string(w[2]);
      } else {
        return makeError("{}: bad property line", where());
      }
      elements.back().properties.push_back(p);
    } else if (w[0] == "end_header") {
      end_header = true;
      break;
    }
  }
  if (!end_header) return makeError("{}: the header has no end_header line", source);
  if (format < 0) return makeError("{}: the header has no format line", source);

  TriangleMesh mesh;
  mesh.source = source;
  PlyReader reader(all.substr(pos), format, source, line_no + 1);
  reader.setHeaderBytes(pos);
  bool have_faces = false;
  for (const PlyElement& e : elements) {
    const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
    int ix = -1, iy = -1, iz = -1, ir = -1, ig = -1, ib = -1, ilist = -1, imat = -1, icat = -1;
    for (int i = 0; i < static_cast<int>(e.properties.size()); ++i) {
      const auto& n = e.properties[i].name;
      if (n == "x") ix = i;
      if (n == "y") iy = i;
      if (n == "z") iz = i;
      if (n == "red") ir = i;
      if (n == "green") ig = i;
      if (n == "blue") ib = i;
      if ((n == "vertex_indices" || n == "vertex_index") && e.properties[i].is_list) ilist = i;
      if (n == "material" || n == "material_index") imat = i;
      if (n == "category") icat = i;
    }
    if (is_vertex && (ix < 0 || iy < 0 || iz < 0))
      return makeError("{}: the vertex element lacks x, y or z", source);
    if (is_face && ilist < 0)
      return makeError("{}: the face element has no vertex_indices list", source);
    if (is_face && imat < 0 && icat < 0) {
      return makeError(
          "{}: faces carry no material: add an integer face property 'material' (with 'comment "
          "material <i> "
          "<name>' header lines) or 'category'",
          source);
    }
    // An element without properties holds no data, whatever its count (a count of 10^12 would
    // otherwise loop without reading a byte).
    if (e.properties.empty()) continue;
    const bool colors = is_vertex && ir >= 0 && ig >= 0 && ib >= 0;
    std::vector<double> values(e.properties.size());
    std::vector<std::uint32_t> list;
    for (std::size_t k = 0; k < e.count; ++k) {
      for (std::size_t p = 0; p < e.properties.size(); ++p) {
        const PlyProperty& prop = e.properties[p];
        if (prop.is_list) {
          auto n = reader.read(prop.count_type);
          if (!n) return n.error();
          // Negated comparisons: a NaN length (float count type) is rejected too.
          if (!(*n >= 0 && *n <= 1000) || *n != std::floor(*n))
            return makeError("{}: bad list length {}", reader.where(), *n);
          list.clear();
          for (int j = 0; j < static_cast<int>(*n); ++j) {
            auto v = reader.read(prop.type);
            if (!v) return v.error();
            if (static_cast<int>(p) == ilist) {
              if (*v != std::floor(*v)) {  // NaN too
                return makeError("{}: face {}: vertex index {} is not an integer", reader.where(),
                                 k, *v);
              }
              if (*v < 0 || *v >= static_cast<double>(mesh.vertices.size())) {
                return makeError("{}: face {}: vertex index {} out of range ({} vertices)",
                                 reader.where(), k, *v, mesh.vertices.size());
              }
              list.push_back(static_cast<std::uint32_t>(*v));
            }
          }
        } else {
          auto v = reader.read(prop.type);
          if (!v) return v.error();
          values[p] = *v;
        }
      }
      if (is_vertex) {
        const Eigen::Vector3d p(values[ix], values[iy], values[iz]);
        if (!p.allFinite()) return makeError("{}: vertex {} is not finite", reader.where(), k);
        mesh.vertices.push_back(p);
        if (colors) {
          mesh.colors.push_back(
              {colorByte(values[ir]), colorByte(values[ig]), colorByte(values[ib])});
        }
      } else if (is_face) {
        have_faces = true;
        if (list.size() < 3)
          return makeError("{}: face {} has fewer than 3 vertices", reader.where(), k);
        std::string name;
        if (imat >= 0) {
          if (!isSmallInteger(values[imat])) {
            return makeError("{}: face {}: material {} is not an integer", reader.where(), k,
                             values[imat]);
          }
          const long index = std::lround(values[imat]);
          const auto it = comment_names.find(index);
          if (it == comment_names.end()) {
            return makeError(
                "{}: face {}: material {} has no 'comment material {} <name>' header line",
                reader.where(), k, index, index);
          }
          name = it->second;
        } else {
          if (!isSmallInteger(values[icat])) {
            return makeError("{}: face {}: category {} is not 0..7 or 255", reader.where(), k,
                             values[icat]);
          }
          const long c = std::lround(values[icat]);
          if (c < 0 || c > 255 || (c >= 8 && c != 255)) {
            return makeError("{}: face {}: category {} is not 0..7 or 255", reader.where(), k, c);
          }
          static constexpr const char* kNames[] = {"wall", "floor",     "ceiling",     "window",
                                                   "door", "furniture", "electronics", "chair"};
          name = c == 255 ? "unknown" : kNames[c];
        }
        const std::uint32_t m = materialIndex(mesh, name, fmt::format("{}: face {}", source, k));
        for (std::size_t i = 1; i + 1 < list.size(); ++i)
          mesh.triangles.push_back({{list[0], list[i], list[i + 1]}, m});
      }
    }
  }
  if (!have_faces || mesh.triangles.empty()) return makeError("{}: no faces", source);
  return mesh;
}

Expected<TriangleMesh> readMesh(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".obj") return readObj(path);
  if (ext == ".ply") return readPly(path);
  return makeError("{}: unknown mesh format '{}' (expected .obj or .ply)", path.string(), ext);
}

}  // namespace sonomap::exporting
