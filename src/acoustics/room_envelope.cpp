#include "sonomap/acoustics/room_envelope.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <optional>
#include <tuple>

namespace sonomap::acoustics {

namespace {

/// Cell marks of the envelope besides the plane ids.
constexpr std::uint8_t kInteriorCell = 254;

/// Area per integer level (a z layer, or a wall offset in voxels).
using LevelHistogram = std::map<int, double>;

/// The outermost level holding at least `share` of the largest level's area: the lowest if
/// `lowest`, else the highest. Of it and its inward neighbour, the one with more area (a surface
/// split over two layers by noise sits where most of it is).
std::optional<int> outermostLevel(const LevelHistogram& h, double share, bool lowest) {
  double largest = 0.0;
  for (const auto& [level, area] : h) largest = std::max(largest, area);
  if (largest <= 0.0) return std::nullopt;
  std::optional<int> found;
  for (const auto& [level, area] : h) {
    if (area < share * largest) continue;
    if (!found || (lowest ? level < *found : level > *found)) found = level;
  }
  const int inward = *found + (lowest ? 1 : -1);
  const auto next = h.find(inward);
  if (next != h.end() && next->second > h.at(*found)) return inward;
  return found;
}

std::array<int, 3> cellOfVoxel(const OccupancyGrid& g, const SurfaceVoxel& v) {
  return {v.key.x - g.origin().x, v.key.y - g.origin().y, v.key.z - g.origin().z};
}

/// Centre of grid cell (x, y) in metres (world frame).
Eigen::Vector2d columnCenter_m(const OccupancyGrid& g, int x, int y) {
  const double res = g.resolution_m();
  return {(g.origin().x + x + 0.5) * res, (g.origin().y + y + 0.5) * res};
}

/// Grid z layers of the floor and the ceiling.
Expected<std::pair<int, int>> findFloorAndCeiling(const OccupancyGrid& g,
                                                  const SurfaceSummary& surfaces,
                                                  const EnvelopeOptions& o) {
  LevelHistogram up, down;
  for (const SurfaceVoxel& v : surfaces.voxels) {
    const int z = cellOfVoxel(g, v)[2];
    if (v.normal.z() >= o.horizontal_min_abs_nz) up[z] += v.area_m2;
    if (v.normal.z() <= -o.horizontal_min_abs_nz) down[z] += v.area_m2;
  }
  const auto floor_z = outermostLevel(up, o.min_level_share, true);
  if (!floor_z) return makeError("envelope: no floor (no surface facing up)");
  const auto ceiling_z = outermostLevel(down, o.min_level_share, false);
  if (!ceiling_z) return makeError("envelope: no ceiling (no surface facing down)");
  if (*ceiling_z - *floor_z < 3) {
    return makeError("envelope: the ceiling ({} voxels) is not above the floor ({} voxels)",
                     *ceiling_z, *floor_z);
  }
  return std::pair{*floor_z, *ceiling_z};
}

struct WallSample {
  Eigen::Vector2d center_m;
  Eigen::Vector2d normal;  ///< horizontal, unit
  double area_m2 = 0.0;
};

/// The vertical surface voxels strictly between floor and ceiling.
std::vector<WallSample> wallSamples(const OccupancyGrid& g, const SurfaceSummary& surfaces,
                                    int floor_z, int ceiling_z, const EnvelopeOptions& o) {
  std::vector<WallSample> out;
  for (const SurfaceVoxel& v : surfaces.voxels) {
    const auto c = cellOfVoxel(g, v);
    if (c[2] <= floor_z || c[2] >= ceiling_z) continue;
    if (std::abs(v.normal.z()) > o.vertical_max_abs_nz) continue;
    const Eigen::Vector2d n(v.normal.x(), v.normal.y());
    if (n.norm() < 1e-6) continue;
    out.push_back({columnCenter_m(g, c[0], c[1]), n.normalized(), v.area_m2});
  }
  return out;
}

/// Dominant horizontal axis of the wall normals (mod 90 deg): the area-weighted circular mean of
/// 4 phi. Near-axis-aligned rooms snap to 0 so that their walls rasterize exactly.
double dominantYaw_rad(const std::vector<WallSample>& walls) {
  double s = 0.0, c = 0.0;
  for (const WallSample& w : walls) {
    const double phi = std::atan2(w.normal.y(), w.normal.x());
    s += w.area_m2 * std::sin(4.0 * phi);
    c += w.area_m2 * std::cos(4.0 * phi);
  }
  const double yaw = 0.25 * std::atan2(s, c);
  return std::abs(yaw) < 0.5 * std::numbers::pi / 180.0 ? 0.0 : yaw;
}

Eigen::Vector2d wallDirection(double yaw_rad, int k) {
  const double a = yaw_rad + 0.5 * std::numbers::pi * k;
  return {std::cos(a), std::sin(a)};
}

/// Offsets s_k of the four outermost walls: the room is d_k . p >= s_k (d_k the wall's normal
/// into the room). Per direction, the outermost level in voxel bins, refined to the area-weighted
/// mean of the samples within one bin of it.
Expected<std::array<double, 4>> findWalls(const std::vector<WallSample>& walls, double yaw_rad,
                                          double res, const EnvelopeOptions& o) {
  std::array<double, 4> offsets{};
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d d = wallDirection(yaw_rad, k);
    LevelHistogram h;
    for (const WallSample& w : walls) {
      if (w.normal.dot(d) >= o.wall_direction_min_cos)
        h[static_cast<int>(std::lround(d.dot(w.center_m) / res))] += w.area_m2;
    }
    const auto level = outermostLevel(h, o.min_level_share, true);
    if (!level) {
      return makeError("envelope: no wall facing {:.0f} deg",
                       std::atan2(d.y(), d.x()) * 180.0 / std::numbers::pi);
    }
    double sum = 0.0, weight = 0.0;
    for (const WallSample& w : walls) {
      if (w.normal.dot(d) < o.wall_direction_min_cos) continue;
      const double s = d.dot(w.center_m);
      if (std::abs(s / res - *level) > 1.5) continue;
      sum += w.area_m2 * s;
      weight += w.area_m2;
    }
    offsets[k] = sum / weight;
  }
  return offsets;
}

/// Columns (x + nx y) strictly inside the four walls. A cell is inside if its centre lies more
/// than 0.6 voxel inside every wall plane: the wall layer itself (within half a voxel of the
/// plane) stays out, also when noise puts the plane between two layers. Two columns of margin
/// keep the wall ring off the grid's padding shell.
std::vector<std::uint8_t> rectangleFootprint(const OccupancyGrid& g, double yaw_rad,
                                             const std::array<double, 4>& offsets) {
  const double res = g.resolution_m();
  std::vector<std::uint8_t> inside(static_cast<std::size_t>(g.nx()) * g.ny(), 0);
  for (int y = 2; y < g.ny() - 2; ++y)
    for (int x = 2; x < g.nx() - 2; ++x) {
      const Eigen::Vector2d c = columnCenter_m(g, x, y);
      bool in = true;
      for (int k = 0; k < 4 && in; ++k)
        in = wallDirection(yaw_rad, k).dot(c) - offsets[k] > 0.6 * res;
      inside[static_cast<std::size_t>(x) + static_cast<std::size_t>(g.nx()) * y] = in;
    }
  return inside;
}

/// Keeps the footprint columns reachable (4-connected) from a column with observed free space
/// without crossing a full-height wall column. Returns true if columns were cut off.
bool cutByFullHeightWalls(const OccupancyGrid& g, int floor_z, int ceiling_z,
                          const EnvelopeOptions& o, std::vector<std::uint8_t>& footprint) {
  const int nx = g.nx();
  const int height = ceiling_z - floor_z - 1;
  std::vector<std::uint8_t> passable(footprint.size(), 0), seed(footprint.size(), 0);
  for (std::size_t c = 0; c < footprint.size(); ++c) {
    if (!footprint[c]) continue;
    const int x = static_cast<int>(c % nx), y = static_cast<int>(c / nx);
    int occupied = 0;
    bool any_free = false;
    for (int z = floor_z + 1; z < ceiling_z; ++z) {
      const std::size_t i = g.index(x, y, z);
      occupied += g.occupied(i);
      any_free = any_free || g.free(i);
    }
    passable[c] = occupied < o.full_height_share * height;
    seed[c] = any_free && passable[c];
  }
  std::vector<std::uint8_t> reached(footprint.size(), 0);
  std::vector<std::size_t> stack;
  for (std::size_t c = 0; c < footprint.size(); ++c) {
    if (!seed[c] || reached[c]) continue;
    reached[c] = 1;
    stack.assign(1, c);
    while (!stack.empty()) {
      const std::size_t i = stack.back();
      stack.pop_back();
      // Footprint columns are never on the grid's border, so the 4 neighbours exist.
      for (const std::size_t j : {i - 1, i + 1, i - nx, i + nx}) {
        if (passable[j] && !reached[j]) {
          reached[j] = 1;
          stack.push_back(j);
        }
      }
    }
  }
  const bool cut = reached != footprint;
  footprint = std::move(reached);
  return cut;
}

/// Columns outside the footprint 8-adjacent to it: the walls' layer (corners included, so that
/// the surface analysis sees closed room corners).
std::vector<std::uint8_t> wallRing(const OccupancyGrid& g, const std::vector<std::uint8_t>& fp) {
  const int nx = g.nx(), ny = g.ny();
  std::vector<std::uint8_t> ring(fp.size(), 0);
  for (int y = 1; y < ny - 1; ++y)
    for (int x = 1; x < nx - 1; ++x) {
      const std::size_t c = static_cast<std::size_t>(x) + static_cast<std::size_t>(nx) * y;
      if (fp[c]) continue;
      for (int dy = -1; dy <= 1 && !ring[c]; ++dy)
        for (int dx = -1; dx <= 1 && !ring[c]; ++dx)
          ring[c] = fp[c + dx + static_cast<std::ptrdiff_t>(nx) * dy];
    }
  return ring;
}

struct EnvelopeGeometry {
  int floor_z = 0, ceiling_z = 0;
  double yaw_rad = 0.0;
  std::array<double, 4> wall_offsets_m{};
  std::vector<std::uint8_t> footprint, ring;
};

/// The wall plane of a ring column: the nearest of the rectangle's walls within one voxel, else
/// an inner wall.
std::uint8_t wallPlaneOf(const OccupancyGrid& g, const EnvelopeGeometry& e, int x, int y) {
  const Eigen::Vector2d c = columnCenter_m(g, x, y);
  int best = -1;
  double best_distance = g.resolution_m();
  for (int k = 0; k < 4; ++k) {
    const double distance = std::abs(wallDirection(e.yaw_rad, k).dot(c) - e.wall_offsets_m[k]);
    if (distance <= best_distance) {
      best = k;
      best_distance = distance;
    }
  }
  if (best < 0) return kInnerWallPlane;
  return static_cast<std::uint8_t>(kFirstWallPlane + best);
}

/// Per cell: its plane id, kInteriorCell, or kNoPlane (outside the envelope).
std::vector<std::uint8_t> classifyCells(const OccupancyGrid& g, const EnvelopeGeometry& e) {
  std::vector<std::uint8_t> cls(g.size(), kNoPlane);
  for (int y = 1; y < g.ny() - 1; ++y)
    for (int x = 1; x < g.nx() - 1; ++x) {
      const std::size_t c = static_cast<std::size_t>(x) + static_cast<std::size_t>(g.nx()) * y;
      if (!e.footprint[c] && !e.ring[c]) continue;
      const std::uint8_t wall = e.ring[c] ? wallPlaneOf(g, e, x, y) : kInteriorCell;
      cls[g.index(x, y, e.floor_z)] = kFloorPlane;
      cls[g.index(x, y, e.ceiling_z)] = kCeilingPlane;
      for (int z = e.floor_z + 1; z < e.ceiling_z; ++z) cls[g.index(x, y, z)] = wall;
    }
  return cls;
}

/// Gives every inferred cell the category of the nearest (26-connected steps along its plane)
/// observed cell of known category on the same plane; unknown if the plane has none.
void inferMaterials(const std::vector<std::uint8_t>& cls, RoomEnvelope& env) {
  OccupancyGrid& g = env.closed;
  std::vector<std::ptrdiff_t> steps;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        if (dx || dy || dz) steps.push_back(g.stride(dx, dy, dz));
  // label: category of the nearest source, kNoPlane while unreached.
  std::vector<std::uint8_t> label(g.size(), kNoPlane);
  std::vector<std::size_t> queue;
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (cls[i] < kNumEnvelopePlanes && !env.inferred[i] && g.category(i) < kNumCategories) {
      label[i] = g.category(i);
      queue.push_back(i);
    }
  }
  // Breadth first from all sources at once: each cell is reached from its nearest source.
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const std::size_t i = queue[head];
    for (const std::ptrdiff_t s : steps) {
      // Boundary cells are never on the padding shell, so every neighbour index is valid.
      const auto j = static_cast<std::size_t>(static_cast<std::ptrdiff_t>(i) + s);
      if (label[j] != kNoPlane || cls[j] != cls[i]) continue;
      label[j] = label[i];
      if (env.inferred[j]) g.set(j, OccupancyGrid::kOccupied, label[i]);
      queue.push_back(j);
    }
  }
}

/// Outside the envelope becomes unknown; the envelope's unobserved boundary cells occupied.
void closeGrid(const std::vector<std::uint8_t>& cls, RoomEnvelope& env) {
  OccupancyGrid& g = env.closed;
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (cls[i] == kNoPlane) {
      g.set(i, OccupancyGrid::kUnknown);
    } else if (cls[i] != kInteriorCell && !g.occupied(i)) {
      g.set(i, OccupancyGrid::kOccupied, kUnknownLabel);
      env.inferred[i] = 1;
    }
  }
}

/// Completes the horizontal cross-sections of the furniture inside the envelope: per z layer, the
/// 4-connected components of observed occupied cells of known category over interior columns;
/// the unknown cells inside a component's bounding rectangle become occupied with the
/// component's most frequent category. A robot path sees a chair's seat only where its back does
/// not hide it, and a table top's far part only from the far side; the hidden part of a
/// cross-section lies within the extent seen of it (rectangular furniture). Free cells are never
/// changed. Returns the number of cells added.
std::size_t completeObjectLayers(const std::vector<std::uint8_t>& cls, const EnvelopeGeometry& e,
                                 const EnvelopeOptions& o, RoomEnvelope& env) {
  OccupancyGrid& g = env.closed;
  const int nx = g.nx(), ny = g.ny();
  const auto max_cells =
      static_cast<std::size_t>(o.object_max_rectangle_m2 / (g.resolution_m() * g.resolution_m()));
  const std::ptrdiff_t up = g.stride(0, 0, 1);
  std::size_t added = 0;
  std::vector<std::uint8_t> seen(static_cast<std::size_t>(nx) * ny);
  std::vector<std::pair<int, int>> stack;
  // Mark changes only after a layer's components are all found, so that cells added for one
  // component never join another.
  std::vector<std::pair<std::size_t, std::uint8_t>> fills;
  for (int z = e.floor_z + 1; z < e.ceiling_z; ++z) {
    const auto object_cell = [&](int x, int y) {
      const std::size_t i = g.index(x, y, z);
      return cls[i] == kInteriorCell && g.occupied(i) && !env.inferred[i] &&
             g.category(i) < kNumCategories;
    };
    std::fill(seen.begin(), seen.end(), 0);
    fills.clear();
    for (int y0 = 1; y0 < ny - 1; ++y0)
      for (int x0 = 1; x0 < nx - 1; ++x0) {
        const std::size_t c0 = static_cast<std::size_t>(x0) + static_cast<std::size_t>(nx) * y0;
        if (seen[c0] || !object_cell(x0, y0)) continue;
        seen[c0] = 1;
        std::size_t cells = 0;
        stack.assign(1, {x0, y0});
        int xmin = x0, xmax = x0, ymin = y0, ymax = y0;
        std::array<std::size_t, kNumCategories> votes{};
        std::size_t horizontal = 0;  // cells with observed free space right above or below
        while (!stack.empty()) {
          const auto [x, y] = stack.back();
          stack.pop_back();
          ++cells;
          const std::size_t i = g.index(x, y, z);
          ++votes[g.category(i)];
          horizontal += g.free(i + up) || g.free(i - up);
          xmin = std::min(xmin, x), xmax = std::max(xmax, x);
          ymin = std::min(ymin, y), ymax = std::max(ymax, y);
          constexpr int kSteps[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
          for (const auto& s : kSteps) {
            const int xn = x + s[0], yn = y + s[1];
            const std::size_t cn = static_cast<std::size_t>(xn) + static_cast<std::size_t>(nx) * yn;
            if (seen[cn] || !object_cell(xn, yn)) continue;
            seen[cn] = 1;
            stack.emplace_back(xn, yn);
          }
        }
        const auto rectangle =
            static_cast<std::size_t>(xmax - xmin + 1) * static_cast<std::size_t>(ymax - ymin + 1);
        // Only horizontal surfaces (a seat, a table top): the cross-sections of a cabinet's
        // sides or a chair's back end where the scan stopped seeing them, not at the object's
        // edge, and their rectangles would vary from layer to layer.
        if (cells < 2 || rectangle > max_cells ||
            static_cast<double>(horizontal) <
                o.object_min_horizontal_share * static_cast<double>(cells))
          continue;
        const auto category =
            static_cast<std::uint8_t>(std::max_element(votes.begin(), votes.end()) - votes.begin());
        for (int y = ymin; y <= ymax; ++y)
          for (int x = xmin; x <= xmax; ++x) {
            const std::size_t i = g.index(x, y, z);
            if (cls[i] == kInteriorCell && g.state(i) == OccupancyGrid::kUnknown)
              fills.emplace_back(i, category);
          }
      }
    for (const auto& [i, category] : fills) {
      if (env.inferred[i]) continue;  // overlapping rectangles
      g.set(i, OccupancyGrid::kOccupied, category);
      env.inferred[i] = 1;
      ++added;
    }
  }
  return added;
}

/// The interior (enclosedInterior: enclosed solid pockets such as a closed cabinet's inside
/// excluded) becomes free, so that the inferred planes face free space like observed ones.
void freeInterior(OccupancyGrid& g) {
  const std::vector<std::uint8_t> interior = enclosedInterior(g);
  for (std::size_t i = 0; i < g.size(); ++i)
    if (interior[i] && !g.free(i)) g.set(i, OccupancyGrid::kFree);
}

void countPlaneCells(const std::vector<std::uint8_t>& cls, RoomEnvelope& env) {
  for (std::size_t i = 0; i < cls.size(); ++i) {
    if (cls[i] >= kNumEnvelopePlanes) continue;
    EnvelopePlane& p = env.summary.planes[cls[i]];
    if (env.inferred[i]) {
      ++p.inferred_cells;
      env.summary.inferred_unknown += env.closed.category(i) >= kNumCategories;
    } else {
      ++p.observed_cells;
    }
  }
}

void describePlanes(const OccupancyGrid& g, const EnvelopeGeometry& e, EnvelopeSummary& env) {
  const double res = g.resolution_m();
  env.floor_z_m = (g.origin().z + e.floor_z + 0.5) * res;
  env.ceiling_z_m = (g.origin().z + e.ceiling_z + 0.5) * res;
  env.yaw_deg = e.yaw_rad * 180.0 / std::numbers::pi;
  env.planes[kFloorPlane] = {"floor", Eigen::Vector3d::UnitZ(), env.floor_z_m, 0, 0};
  env.planes[kCeilingPlane] = {"ceiling", -Eigen::Vector3d::UnitZ(), -env.ceiling_z_m, 0, 0};
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d d = wallDirection(e.yaw_rad, k);
    env.planes[kFirstWallPlane + k] = {
        fmt::format("wall {}", k), Eigen::Vector3d(d.x(), d.y(), 0.0), e.wall_offsets_m[k], 0, 0};
  }
  env.planes[kInnerWallPlane] = {"inner walls", Eigen::Vector3d::Zero(), 0.0, 0, 0};
  std::size_t inside = 0, ring = 0;
  for (std::size_t c = 0; c < e.footprint.size(); ++c) {
    inside += e.footprint[c];
    ring += e.ring[c];
  }
  env.footprint_area_m2 =
      (static_cast<double>(inside) + 0.5 * static_cast<double>(ring)) * res * res;
}

}  // namespace

Expected<RoomEnvelope> buildRoomEnvelope(const OccupancyGrid& g, const SurfaceSummary& surfaces,
                                         const EnvelopeOptions& o) {
  EnvelopeGeometry e;
  auto levels = findFloorAndCeiling(g, surfaces, o);
  if (!levels) return levels.error();
  std::tie(e.floor_z, e.ceiling_z) = *levels;
  const std::vector<WallSample> walls = wallSamples(g, surfaces, e.floor_z, e.ceiling_z, o);
  if (walls.empty()) return makeError("envelope: no wall between the floor and the ceiling");
  e.yaw_rad = dominantYaw_rad(walls);
  auto offsets = findWalls(walls, e.yaw_rad, g.resolution_m(), o);
  if (!offsets) return offsets.error();
  e.wall_offsets_m = *offsets;
  e.footprint = rectangleFootprint(g, e.yaw_rad, e.wall_offsets_m);
  const bool cut = cutByFullHeightWalls(g, e.floor_z, e.ceiling_z, o, e.footprint);
  if (std::none_of(e.footprint.begin(), e.footprint.end(), [](std::uint8_t v) { return v; }))
    return makeError("envelope: no observed free space between the walls");
  e.ring = wallRing(g, e.footprint);

  RoomEnvelope env;
  env.closed = g;
  env.inferred.assign(g.size(), 0);
  env.summary.shape = cut ? EnvelopeShape::kCutRectangle : EnvelopeShape::kRectangle;
  const std::vector<std::uint8_t> cls = classifyCells(g, e);
  closeGrid(cls, env);
  inferMaterials(cls, env);
  if (o.complete_objects) env.summary.object_cells = completeObjectLayers(cls, e, o, env);
  freeInterior(env.closed);
  describePlanes(g, e, env.summary);
  countPlaneCells(cls, env);
  return env;
}

EnvelopeAreas splitEnvelopeAreas(const RoomEnvelope& envelope,
                                 const SurfaceSummary& closed_surfaces) {
  EnvelopeAreas out;
  for (const SurfaceVoxel& v : closed_surfaces.voxels) {
    std::size_t i = 0;
    const bool inferred = envelope.closed.cellOfKey(v.key, i) && envelope.inferred[i];
    auto& by_category = inferred ? out.inferred_by_category_m2 : out.observed_by_category_m2;
    if (v.category < kNumCategories) {
      by_category[v.category] += v.area_m2;
    } else {
      (inferred ? out.inferred_unknown_m2 : out.observed_unknown_m2) += v.area_m2;
    }
    (inferred ? out.inferred_m2 : out.observed_m2) += v.area_m2;
  }
  return out;
}

}  // namespace sonomap::acoustics
