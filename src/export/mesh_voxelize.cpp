#include "sonomap/export/mesh_voxelize.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <unordered_map>
#include <vector>

#include <Eigen/Geometry>

#include "sonomap/acoustics/occupancy_grid.hpp"

namespace sonomap::exporting {

std::optional<std::uint8_t> categoryForMaterialName(
    const std::string& name, const acoustics::MaterialAssignment& assignment) {
  const std::string n = acoustics::normalizedMaterialName(name);
  if (n.empty()) return std::nullopt;
  if (n == "unknown") return kUnknownLabel;
  for (int c = 0; c < kNumCategories; ++c) {
    if (acoustics::normalizedMaterialName(kCategoryNames[c]) == n)
      return static_cast<std::uint8_t>(c);
  }
  for (int c = 0; c < kNumCategories; ++c) {
    if (acoustics::normalizedMaterialName(assignment.material_names[c]) == n)
      return static_cast<std::uint8_t>(c);
  }
  return std::nullopt;
}

bool triangleOverlapsBox(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                         const Eigen::Vector3d& c, const Eigen::Vector3d& center, double half) {
  const Eigen::Vector3d v0 = a - center, v1 = b - center, v2 = c - center;
  // Box face axes, half-open: the box owns its lower faces, not its upper ones.
  for (int i = 0; i < 3; ++i) {
    const double lo = std::min({v0[i], v1[i], v2[i]}), hi = std::max({v0[i], v1[i], v2[i]});
    if (hi < -half || lo >= half) return false;
  }
  const Eigen::Vector3d e[3] = {v1 - v0, v2 - v1, v0 - v2};
  // The 9 edge x axis cross products.
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d axis = Eigen::Vector3d::Unit(i).cross(e[k]);
      if (axis.squaredNorm() < 1e-30) continue;
      const double p0 = axis.dot(v0), p1 = axis.dot(v1), p2 = axis.dot(v2);
      const double r = half * (std::abs(axis[0]) + std::abs(axis[1]) + std::abs(axis[2]));
      if (std::min({p0, p1, p2}) > r || std::max({p0, p1, p2}) < -r) return false;
    }
  }
  // The triangle's plane.
  const Eigen::Vector3d n = e[0].cross(e[1]);
  const double r = half * n.cwiseAbs().sum();
  const double d = n.dot(v0);
  return std::abs(d) <= r;
}

namespace {

/// The mesh's vertices in metres; errors for non-finite ones and ones beyond the key range.
Expected<std::vector<Eigen::Vector3d>> verticesInMetres(const TriangleMesh& mesh,
                                                        const VoxelizeOptions& options) {
  const double scale = options.scale_m_per_unit, res = options.resolution_m;
  if (!(std::isfinite(scale) && scale > 0.0))
    return makeError("voxelize {}: --scale {} must be a positive number", mesh.source, scale);
  std::vector<Eigen::Vector3d> out;
  out.reserve(mesh.vertices.size());
  for (const auto& v : mesh.vertices) {
    if (!v.allFinite()) return makeError("{}: a vertex is not finite", mesh.source);
    const Eigen::Vector3d v_m = v * scale;
    if ((v_m.cwiseAbs().array() > 1e6 * res).any()) {
      return makeError("{}: vertex ({}, {}, {}) m is too far from the origin for {} m voxels",
                       mesh.source, v_m.x(), v_m.y(), v_m.z(), res);
    }
    out.push_back(v_m);
  }
  return out;
}

/// What a mesh far too large for its resolution most likely is.
std::string unitHint(double largest_extent_m) {
  if (largest_extent_m > 1000.0) return "is the mesh in millimetres? use --scale 0.001";
  if (largest_extent_m > 200.0)
    return "is the mesh in centimetres or millimetres? use --scale 0.01 or --scale 0.001";
  return "use a coarser --resolution";
}

/// Refuses, from the bounds and the triangle areas alone, a mesh whose grid or surface would not
/// fit in memory: rasterizing a room in millimetres read as metres takes minutes and then
/// gigabytes before it fails.
Status checkGridSize(const TriangleMesh& mesh, const std::vector<Eigen::Vector3d>& vertices_m,
                     const VoxelizeOptions& options) {
  if (mesh.triangles.empty()) return {};
  const double res = options.resolution_m;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  // A plane of area A touches about A (|n_x| + |n_y| + |n_z|) / res^2 voxels.
  double surface_voxels = 0.0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d& a = vertices_m[t.vertices[0]];
    const Eigen::Vector3d& b = vertices_m[t.vertices[1]];
    const Eigen::Vector3d& c = vertices_m[t.vertices[2]];
    lo = lo.cwiseMin(a).cwiseMin(b).cwiseMin(c);
    hi = hi.cwiseMax(a).cwiseMax(b).cwiseMax(c);
    surface_voxels += 0.5 * (b - a).cross(c - a).cwiseAbs().sum() / (res * res);
  }
  const Eigen::Vector3d extent_m = hi - lo;
  // The analysis' dense grid: the bounds rounded out to 8-voxel blocks, plus a voxel of padding
  // per side (OccupancyGrid::build), at worst 10 voxels more than the bounds.
  double grid_voxels = 1.0;
  for (int i = 0; i < 3; ++i) grid_voxels *= std::floor(extent_m[i] / res) + 10.0;
  const bool needs_grid = options.fill_interior || options.outside_free;
  const bool grid_too_large =
      needs_grid && grid_voxels > static_cast<double>(options.max_grid_voxels);
  if (!grid_too_large && surface_voxels <= static_cast<double>(options.max_surface_voxels))
    return {};
  return makeError(
      "{}: bounds {:.4g} x {:.4g} x {:.4g} m need {:.3g} voxels ({:.3g} on the surface) at {} m, "
      "more than the {:.3g} ({:.3g} on the surface) a map can hold: {}",
      mesh.source, extent_m.x(), extent_m.y(), extent_m.z(), grid_voxels, surface_voxels, res,
      static_cast<double>(options.max_grid_voxels), static_cast<double>(options.max_surface_voxels),
      unitHint(extent_m.maxCoeff()));
}

/// Per voxel: the sum of area x centroid and the area of the mesh inside it (voxel units).
using SurfaceSums = std::unordered_map<map::VoxelKey, Eigen::Vector4d, map::VoxelKeyHash>;

/// Area x centroid and area of triangle abc clipped to the unit box at `lo` (Sutherland-Hodgman
/// against its 6 planes, inclusive: a triangle on a face the box owns keeps its area).
Eigen::Vector4d clippedAreaMoments(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                   const Eigen::Vector3d& c, const Eigen::Vector3d& lo) {
  // Each plane adds at most one vertex: 3 + 6.
  constexpr int kMaxVertices = 9;
  std::array<Eigen::Vector3d, kMaxVertices> poly{a, b, c}, next{};
  int n = 3;
  for (int axis = 0; axis < 3 && n > 0; ++axis) {
    for (int side = 0; side < 2 && n > 0; ++side) {
      // Signed distance inside the plane: x - lo (side 0) or lo + 1 - x (side 1).
      const auto inside = [&](const Eigen::Vector3d& p) {
        return side == 0 ? p[axis] - lo[axis] : lo[axis] + 1.0 - p[axis];
      };
      int m = 0;
      for (int i = 0; i < n && m < kMaxVertices; ++i) {
        const Eigen::Vector3d& p = poly[i];
        const Eigen::Vector3d& q = poly[(i + 1) % n];
        const double dp = inside(p), dq = inside(q);
        if (dp >= 0) next[m++] = p;
        if ((dp >= 0) != (dq >= 0) && m < kMaxVertices) next[m++] = p + (q - p) * (dp / (dp - dq));
      }
      poly.swap(next);
      n = m;
    }
  }
  Eigen::Vector4d out = Eigen::Vector4d::Zero();
  for (int i = 1; i + 1 < n; ++i) {
    const double area = 0.5 * (poly[i] - poly[0]).cross(poly[i + 1] - poly[0]).norm();
    out.head<3>() += area * (poly[0] + poly[i] + poly[i + 1]) / 3.0;
    out[3] += area;
  }
  if (out[3] <= 0.0 && n > 0) {
    // A triangle that only touches the box (an edge or a corner): its points, with no weight
    // against any real area.
    constexpr double kTouchWeight = 1e-9;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) mean += poly[i];
    out.head<3>() = kTouchWeight * mean / static_cast<double>(n);
    out[3] = kTouchWeight;
  }
  return out;
}

/// Marks every voxel triangle abc (voxel units, key space) overlaps occupied with `category`,
/// and adds the triangle's area inside each to `sums`.
void rasterizeTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                       std::uint8_t category, const Rgb8* color, map::VoxelMap& m,
                       SurfaceSums& sums) {
  const float occupied = m.model().clamp_max;
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const Eigen::Vector3d lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
  const map::VoxelKey klo = map::pointToKey(lo, 1.0), khi = map::pointToKey(hi, 1.0);
  // Walk the columns along the normal's dominant axis; in each, only the voxels the plane can
  // reach (a few), not the whole bounding box (huge for a large tilted triangle).
  int axis = 0;
  n.cwiseAbs().maxCoeff(&axis);
  const int u = (axis + 1) % 3, w = (axis + 2) % 3;
  // One voxel of slack on each side: the separating-axis test decides, not the rounding of
  // a coordinate that lies exactly on a voxel boundary.
  const std::array<int, 3> klo_a = {klo.x - 1, klo.y - 1, klo.z - 1},
                           khi_a = {khi.x + 1, khi.y + 1, khi.z + 1};
  const double nd = n.dot(a);
  for (int ku = klo_a[u]; ku <= khi_a[u]; ++ku) {
    for (int kw = klo_a[w]; kw <= khi_a[w]; ++kw) {
      // Plane height along `axis` at the column's 4 corners bounds the voxels to test.
      double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
      for (int cu = 0; cu <= 1; ++cu)
        for (int cw = 0; cw <= 1; ++cw) {
          const double pu = ku + cu, pw = kw + cw;
          const double z = (nd - n[u] * pu - n[w] * pw) / n[axis];
          zmin = std::min(zmin, z);
          zmax = std::max(zmax, z);
        }
      const int k0 = std::max(klo_a[axis], map::coordToKey(zmin, 1.0) - 1);
      const int k1 = std::min(khi_a[axis], map::coordToKey(zmax, 1.0) + 1);
      for (int ka = k0; ka <= k1; ++ka) {
        std::array<int, 3> key{};
        key[axis] = ka;
        key[u] = ku;
        key[w] = kw;
        const map::VoxelKey k{key[0], key[1], key[2]};
        if (!triangleOverlapsBox(a, b, c, Eigen::Vector3d(k.x + 0.5, k.y + 0.5, k.z + 0.5), 0.5))
          continue;
        m.setLogOdds(k, occupied);
        m.addObservation(k, color, category);
        sums.try_emplace(k, Eigen::Vector4d::Zero()).first->second +=
            clippedAreaMoments(a, b, c, Eigen::Vector3d(k.x, k.y, k.z));
      }
    }
  }
}

/// Labels of the enclosed components (0: occupied or outside) and their sizes (index 0 unused).
struct Components {
  std::vector<std::uint32_t> label;
  std::vector<std::size_t> sizes{0};
};

Components enclosedComponents(const acoustics::OccupancyGrid& g,
                              const std::vector<std::uint8_t>& outside) {
  Components out;
  out.label.assign(g.size(), 0);
  std::vector<std::size_t> stack;
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (out.label[i] || outside[i] || g.occupied(i)) continue;
    const auto id = static_cast<std::uint32_t>(out.sizes.size());
    out.sizes.push_back(0);
    out.label[i] = id;
    stack.push_back(i);
    while (!stack.empty()) {
      const std::size_t j = stack.back();
      stack.pop_back();
      ++out.sizes[id];
      const auto cell = g.cellOf(j);
      for (const auto& d : acoustics::kFaceDirections) {
        const int x = cell[0] + d[0], y = cell[1] + d[1], z = cell[2] + d[2];
        if (!g.inside(x, y, z)) continue;
        const std::size_t q = g.index(x, y, z);
        if (!out.label[q] && !outside[q] && !g.occupied(q)) {
          out.label[q] = id;
          stack.push_back(q);
        }
      }
    }
  }
  return out;
}

/// The largest enclosed component is the room only if it fills a good part of the bounding box:
/// in an open mesh (ceiling faces deleted) it is the closed inside of a radiator or a cabinet.
Status checkRoomIsPlausible(const std::string& source, const map::VoxelMap& m,
                            std::size_t room_voxels, double min_fraction) {
  const double res = m.resolution_m();
  const auto bounds = m.occupiedBounds();  // the mesh's voxels, before any is marked free
  if (!bounds) return {};
  const Eigen::Vector3d bounds_m = bounds->max_m - bounds->min_m;
  const double fraction = static_cast<double>(room_voxels) * res * res * res / bounds_m.prod();
  if (fraction >= min_fraction) return {};
  return makeError(
      "{}: the mesh is not closed at {} m resolution: its largest enclosed space ({:.2g} m3) fills "
      "only {:.2g} % of its bounding box ({:.2f} x {:.2f} x {:.2f} m; a room fills at least {:.0f} "
      "%), "
      "so it is the inside of an "
      "object (a radiator, a cabinet), not the room; close the mesh (add the missing ceiling, wall "
      "or floor faces), or pass --seed X Y Z inside the room if the room is that small part",
      source, res, static_cast<double>(room_voxels) * res * res * res, 100.0 * fraction,
      bounds_m.x(), bounds_m.y(), bounds_m.z(), min_fraction * 100.0);
}

}  // namespace

Expected<VoxelizedMesh> voxelizeMesh(const TriangleMesh& mesh,
                                     const acoustics::MaterialAssignment& assignment,
                                     const VoxelizeOptions& options) {
  map::MapOptions map_options;
  map_options.resolution_m = options.resolution_m;
  map_options.occupancy = options.occupancy;
  if (Status s = map_options.validate(); !s)
    return makeError("voxelize {}: {}", mesh.source, s.error().message);
  const double res = options.resolution_m;

  // Resolve every material name to a category first: unknown names are an error up front.
  std::optional<std::uint8_t> fallback;
  if (!options.default_material.empty()) {
    fallback = categoryForMaterialName(options.default_material, assignment);
    if (!fallback) {
      return makeError(
          "--default-material '{}' is neither a category nor a material assigned to one",
          options.default_material);
    }
  }
  VoxelizedMesh out{map::VoxelMap(map_options), {}};
  std::vector<std::uint8_t> categories(mesh.material_names.size(), kUnknownLabel);
  std::vector<bool> used(mesh.material_names.size(), false);
  for (const auto& t : mesh.triangles) used[t.material] = true;
  for (std::size_t m = 0; m < mesh.material_names.size(); ++m) {
    if (!used[m]) continue;
    auto c = categoryForMaterialName(mesh.material_names[m], assignment);
    if (!c) {
      if (!fallback) {
        if (mesh.material_names[m].empty()) {
          return makeError(
              "{}: faces without a material; pass a default material (--default-material)",
              m < mesh.material_origins.size() ? mesh.material_origins[m] : mesh.source);
        }
        return makeError(
            "{}: material '{}' is neither a category name nor a material assigned to a category "
            "(assigned: {}, {}, {}, "
            "{}, {}, {}, {}, {}); assign it to a category (--assignment) or pass "
            "--default-material",
            m < mesh.material_origins.size() ? mesh.material_origins[m] : mesh.source,
            mesh.material_names[m], assignment.material_names[0], assignment.material_names[1],
            assignment.material_names[2], assignment.material_names[3],
            assignment.material_names[4], assignment.material_names[5],
            assignment.material_names[6], assignment.material_names[7]);
      }
      c = fallback;
    }
    categories[m] = *c;
    out.stats.material_categories.emplace_back(mesh.material_names[m], *c);
  }
  const auto vertices_m = verticesInMetres(mesh, options);
  if (!vertices_m) return vertices_m.error();
  if (Status s = checkGridSize(mesh, *vertices_m, options); !s) return s.error();

  map::VoxelMap& m = out.map;
  const double inv = 1.0 / res;
  SurfaceSums surface_sums;
  for (const auto& t : mesh.triangles) {
    ++out.stats.triangles;
    // Voxel units (key space): boxes are [k, k + 1) exactly, so a wall on a voxel boundary in
    // metres (x = 4.0 at 5 cm) lands on an integer and the half-open rule decides, not rounding.
    const Eigen::Vector3d a = (*vertices_m)[t.vertices[0]] * inv;
    const Eigen::Vector3d b = (*vertices_m)[t.vertices[1]] * inv;
    const Eigen::Vector3d c = (*vertices_m)[t.vertices[2]] * inv;
    const Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-12) {
      ++out.stats.degenerate_triangles;
      continue;
    }
    const std::uint8_t category = categories[t.material];
    Rgb8 color{};
    const bool has_color = !mesh.colors.empty();
    if (has_color) {
      const Rgb8 ca = mesh.colors[t.vertices[0]], cb = mesh.colors[t.vertices[1]],
                 cc = mesh.colors[t.vertices[2]];
      color = {static_cast<std::uint8_t>((ca.r + cb.r + cc.r + 1) / 3),
               static_cast<std::uint8_t>((ca.g + cb.g + cc.g + 1) / 3),
               static_cast<std::uint8_t>((ca.b + cb.b + cc.b + 1) / 3)};
    }
    rasterizeTriangle(a, b, c, category, has_color ? &color : nullptr, m, surface_sums);
  }
  // Each voxel's surface position: the area-weighted centroid of the mesh inside it, so that a
  // wall keeps its place within its voxel layer (the volume and area analysis use it).
  for (const auto& [k, sum] : surface_sums) {
    const Eigen::Vector3d centroid = sum.head<3>() / sum[3];
    m.attributesFor(k).setSurfaceOffset(centroid.x() - k.x - 0.5, centroid.y() - k.y - 0.5,
                                        centroid.z() - k.z - 0.5);
  }
  out.stats.occupied_voxels = m.stats().occupied_voxels;
  if (out.stats.occupied_voxels == 0)
    return makeError("{}: no voxel was hit (all triangles degenerate?)", mesh.source);

  if (!options.fill_interior && !options.outside_free) return out;
  auto grid = acoustics::OccupancyGrid::build(m);
  if (!grid) return makeError("voxelize {}: {}", mesh.source, grid.error().message);
  const auto& g = *grid;
  const std::vector<std::uint8_t> outside = g.outside();
  const float free_log_odds = m.model().clamp_min;
  if (options.fill_interior) {
    // Label the enclosed components; the room is the largest (or the seed's).
    const Components comps = enclosedComponents(g, outside);
    const auto& label = comps.label;
    const auto& sizes = comps.sizes;
    out.stats.enclosed_components = sizes.size() - 1;
    std::uint32_t room = 0;
    if (options.seed_W) {
      std::size_t i = 0;
      const map::VoxelKey k = m.keyOf(*options.seed_W);
      if (!g.cellOfKey(k, i))
        return makeError("{}: the seed point is outside the mesh's bounds", mesh.source);
      if (g.occupied(i))
        return makeError("{}: the seed point lies in an occupied voxel", mesh.source);
      if (outside[i]) {
        return makeError(
            "{}: the seed point is not enclosed: the mesh has a gap at {} m resolution (or the "
            "seed is "
            "outside the room)",
            mesh.source, res);
      }
      room = label[i];
    } else {
      for (std::uint32_t id = 1; id < sizes.size(); ++id) {
        if (sizes[id] > sizes[room]) room = id;
      }
      if (room == 0 && !options.outside_free) {
        return makeError(
            "{}: the mesh is not closed: it encloses no space at {} m resolution (close it, try a "
            "finer resolution, or mark the outside free for a single object)",
            mesh.source, res);
      }
      if (room != 0 && !options.outside_free) {
        if (Status s = checkRoomIsPlausible(mesh.source, m, sizes[room], options.min_room_fraction);
            !s)
          return s.error();
      }
    }
    for (std::size_t i = 0; room != 0 && i < g.size(); ++i) {
      if (label[i] == room) {
        m.setLogOdds(g.keyOf(i), free_log_odds);
        ++out.stats.interior_voxels;
      }
    }
  }
  if (options.outside_free) {
    for (std::size_t i = 0; i < g.size(); ++i) {
      if (outside[i]) {
        m.setLogOdds(g.keyOf(i), free_log_odds);
        ++out.stats.outside_voxels;
      }
    }
  }
  return out;
}

}  // namespace sonomap::exporting
