#include "sonomap/simulation/acoustic_scene.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

namespace sonomap::simulation {
namespace {

constexpr std::int32_t kNone = -1;

double meanScattering(const acoustics::Material& m, double fallback) {
  double sum = 0.0;
  for (int b = 0; b < kNumAnalysisBands; ++b) {
    const double s = m.scattering[acoustics::kFirstAnalysisBand + b];
    if (std::isnan(s)) return fallback;  // partial data: the default, not a biased mean
    sum += s;
  }
  return sum / kNumAnalysisBands;
}

/// Least-squares plane of `points` (the normal is the covariance's smallest eigenvector),
/// oriented like `hint`.
void fitPlane(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& hint,
              Eigen::Vector3d& normal, double& offset) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : points) cov += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  normal = eig.eigenvectors().col(0).normalized();
  if (normal.dot(hint) < 0) normal = -normal;
  offset = normal.dot(mean);
}

/// Two-pass chamfer transform with the 26-neighbourhood, exact for the Chebyshev distance: the
/// forward pass takes the 13 neighbours already visited in raster order, the backward pass the
/// other 13.
std::vector<std::uint8_t> chebyshevClearance(const acoustics::OccupancyGrid& g) {
  std::vector<std::uint8_t> d(g.size(), 255);
  for (std::size_t i = 0; i < g.size(); ++i)
    if (g.occupied(i) || g.onShell(i)) d[i] = 0;
  std::vector<std::ptrdiff_t> before;  // neighbours earlier in raster order
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        if (g.stride(dx, dy, dz) < 0) before.push_back(g.stride(dx, dy, dz));
  // Shell cells are 0 and never updated, so neighbours of updated cells are inside the grid.
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (d[i] == 0) continue;
    int best = d[i];
    for (const std::ptrdiff_t s : before)
      best = std::min(best, d[static_cast<std::size_t>(static_cast<std::ptrdiff_t>(i) + s)] + 1);
    d[i] = static_cast<std::uint8_t>(std::min(best, 255));
  }
  for (std::size_t i = g.size(); i-- > 0;) {
    if (d[i] == 0) continue;
    int best = d[i];
    for (const std::ptrdiff_t s : before)
      best = std::min(best, d[static_cast<std::size_t>(static_cast<std::ptrdiff_t>(i) - s)] + 1);
    d[i] = static_cast<std::uint8_t>(std::min(best, 255));
  }
  return d;
}

}  // namespace

Status SceneOptions::validate() const {
  if (!(default_scattering >= 0.0 && default_scattering <= 1.0))
    return makeError("scattering {} must be in [0, 1]", default_scattering);
  if (!(plane_max_angle_deg > 0.0 && plane_max_angle_deg < 90.0))
    return makeError("plane angle {} deg must be in (0, 90)", plane_max_angle_deg);
  if (!(plane_max_distance_voxels > 0.0 && plane_max_distance_voxels <= 3.0))
    return makeError("plane distance {} voxels must be in (0, 3]", plane_max_distance_voxels);
  return {};
}

Expected<AcousticScene> AcousticScene::build(const map::VoxelMap& map,
                                             const acoustics::MaterialDatabase& database,
                                             const acoustics::MaterialAssignment& assignment,
                                             const SceneOptions& options) {
  if (Status s = options.validate(); !s) return s.error();
  AcousticScene scene;
  {
    auto grid = acoustics::OccupancyGrid::build(map, options.grid);
    if (!grid) return grid.error();
    scene.grid_ = std::move(grid).value();
  }
  if (acoustics::analyzeVolume(scene.grid_).method == acoustics::VolumeMethod::kEnclosed) {
    scene.closure_ = "closed";
  } else if (!options.envelope.enabled) {
    scene.closure_ = "open: the envelope is off";
  } else {
    const auto open_surfaces = acoustics::analyzeSurfaces(scene.grid_, options.surfaces);
    auto envelope = acoustics::buildRoomEnvelope(scene.grid_, open_surfaces, options.envelope);
    if (envelope) {
      scene.grid_ = std::move(envelope->closed);
      for (const std::uint8_t i : envelope->inferred) scene.inferred_cells_ += i;
      scene.closure_ = "envelope";
    } else {
      scene.closure_ = "open: " + envelope.error().message;
    }
  }
  const auto& g = scene.grid_;
  if (g.size() > options.max_cells) {
    return makeError(
        "the map's bounding box ({} x {} x {} voxels) exceeds the simulation's limit "
        "of {} cells; use a coarser map",
        g.nx(), g.ny(), g.nz(), options.max_cells);
  }
  const double res = g.resolution_m();
  scene.clearance_ = chebyshevClearance(g);
  scene.origin_m_ = Eigen::Vector3d(g.origin().x, g.origin().y, g.origin().z) * res;

  const acoustics::SurfaceSummary surfaces = acoustics::analyzeSurfaces(g, options.surfaces);
  scene.volume_ = acoustics::analyzeVolume(g);
  scene.surface_area_m2_ = surfaces.total_area_m2;

  // Materials: one per category, then the unknown surfaces' one. Only the categories the
  // surfaces have need one (a partial assignment leaves the others unresolved).
  std::array<bool, kNumCategories> used{};
  for (const auto& v : surfaces.voxels)
    if (v.category < kNumCategories) used[v.category] = true;
  for (int c = 0; c < kNumCategories; ++c) {
    const std::string& name = assignment.material_names[c];
    const acoustics::Material* m = database.find(name);
    if (!m && used[c]) {
      return makeError("category {} is assigned material '{}', which the database does not have",
                       categoryName(static_cast<std::uint8_t>(c)), name);
    }
    scene.materials_.push_back(
        m ? SceneMaterial{m->name, m->analysisAbsorption(),
                          meanScattering(*m, options.default_scattering)}
          : SceneMaterial{name + " (not in the map)", {}, options.default_scattering});
  }

  if (!options.unknown_material.empty()) {
    const acoustics::Material* m = database.find(options.unknown_material);
    if (!m) {
      return makeError("unknown-surface material '{}' is not in the database",
                       options.unknown_material);
    }
    scene.materials_.push_back(
        {m->name, m->analysisAbsorption(), meanScattering(*m, options.default_scattering)});
  } else {
    // Like the analysis (room_acoustics.hpp): the area-weighted mean of the known surfaces.
    BandValues sum{};
    double area = 0.0, scattering = 0.0;
    for (const auto& v : surfaces.voxels) {
      if (v.category >= kNumCategories) continue;
      const auto& m = scene.materials_[v.category];
      for (int b = 0; b < kNumAnalysisBands; ++b) sum[b] += v.area_m2 * m.absorption[b];
      scattering += v.area_m2 * m.scattering;
      area += v.area_m2;
    }
    SceneMaterial unknown{"mean of the known surfaces", {}, options.default_scattering};
    if (area > 0) {
      for (int b = 0; b < kNumAnalysisBands; ++b) unknown.absorption[b] = sum[b] / area;
      unknown.scattering = scattering / area;
    } else {
      unknown.absorption.fill(0.1);  // nothing known: a moderate, documented guess
      unknown.name = "no known surfaces: absorption 0.1";
    }
    scene.materials_.push_back(unknown);
  }

  // Surface normals per cell.
  scene.surface_of_cell_.assign(g.size(), kNone);
  scene.plane_of_cell_.assign(g.size(), kNone);
  std::vector<std::size_t> cell_of_surface(surfaces.voxels.size());
  std::vector<Eigen::Vector3d> centers(surfaces.voxels.size());
  scene.surface_normals_.reserve(surfaces.voxels.size());
  for (std::size_t s = 0; s < surfaces.voxels.size(); ++s) {
    std::size_t cell = 0;
    const bool inside = g.cellOfKey(surfaces.voxels[s].key, cell);
    (void)inside;  // every surface voxel comes from the grid
    cell_of_surface[s] = cell;
    // The surface's position in its voxel where the map knows it (else the centre): the planes,
    // and the image sources mirrored in them, sit where the walls are.
    centers[s] = scene.cellCenter(cell) + res * Eigen::Vector3d(g.surfaceOffset(cell, 0),
                                                                g.surfaceOffset(cell, 1),
                                                                g.surfaceOffset(cell, 2));
    scene.surface_of_cell_[cell] = static_cast<std::int32_t>(s);
    scene.surface_normals_.push_back(surfaces.voxels[s].normal);
  }

  // Planes by region growing: neighbours (26-connected) with a close normal, near the plane.
  const double cos_max = std::cos(options.plane_max_angle_deg * M_PI / 180.0);
  const double tol_m = options.plane_max_distance_voxels * res;
  std::vector<std::int32_t> plane_of_surface(surfaces.voxels.size(), kNone);
  std::vector<std::int32_t> tag(surfaces.voxels.size(), kNone);
  std::vector<std::size_t> region, queue;
  std::vector<Eigen::Vector3d> region_points;
  const auto forNeighbours = [&](std::size_t cell, auto&& f) {
    const auto c = g.cellOf(cell);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if ((dx | dy | dz) == 0 || !g.inside(c[0] + dx, c[1] + dy, c[2] + dz)) continue;
          const std::int32_t w = scene.surface_of_cell_[g.index(c[0] + dx, c[1] + dy, c[2] + dz)];
          if (w != kNone) f(static_cast<std::size_t>(w));
        }
  };
  for (std::size_t seed = 0; seed < surfaces.voxels.size(); ++seed) {
    if (plane_of_surface[seed] != kNone || tag[seed] != kNone) continue;
    const Eigen::Vector3d seed_normal = surfaces.voxels[seed].normal.cast<double>();
    if (seed_normal.squaredNorm() < 0.5) continue;
    Eigen::Vector3d n = seed_normal;
    double d = n.dot(centers[seed]);
    region.assign(1, seed);
    queue.assign(1, seed);
    tag[seed] = static_cast<std::int32_t>(seed);
    std::size_t next_fit = 8;
    while (!queue.empty()) {
      const std::size_t v = queue.back();
      queue.pop_back();
      forNeighbours(cell_of_surface[v], [&](std::size_t w) {
        if (plane_of_surface[w] != kNone || tag[w] == static_cast<std::int32_t>(seed)) return;
        if (surfaces.voxels[w].normal.cast<double>().dot(n) < cos_max) return;
        if (std::abs(n.dot(centers[w]) - d) > tol_m) return;
        tag[w] = static_cast<std::int32_t>(seed);
        region.push_back(w);
        queue.push_back(w);
      });
      if (region.size() >= next_fit) {  // refit as the region doubles: O(n log n) in all
        region_points.clear();
        for (const std::size_t r : region) region_points.push_back(centers[r]);
        fitPlane(region_points, seed_normal, n, d);
        next_fit *= 2;
      }
    }
    if (region.size() < options.plane_min_voxels) continue;
    region_points.clear();
    for (const std::size_t r : region) region_points.push_back(centers[r]);
    fitPlane(region_points, seed_normal, n, d);
    const auto id = static_cast<std::int32_t>(scene.planes_.size());
    for (const std::size_t r : region) plane_of_surface[r] = id;
    scene.planes_.push_back({n, d, 0, 0.0, 0});
  }
  // Edges and corners (normals bent by both surfaces) join a neighbouring plane they lie on.
  for (int pass = 0; pass < 4; ++pass) {
    bool changed = false;
    for (std::size_t s = 0; s < surfaces.voxels.size(); ++s) {
      if (plane_of_surface[s] != kNone) continue;
      forNeighbours(cell_of_surface[s], [&](std::size_t w) {
        const std::int32_t p = plane_of_surface[w];
        if (p == kNone || plane_of_surface[s] != kNone) return;
        const ScenePlane& plane = scene.planes_[static_cast<std::size_t>(p)];
        if (std::abs(plane.normal.dot(centers[s]) - plane.offset_m) > tol_m) return;
        plane_of_surface[s] = p;
        changed = true;
      });
    }
    if (!changed) break;
  }
  std::vector<std::array<double, kNumCategories + 1>> material_area(scene.planes_.size());
  for (std::size_t s = 0; s < surfaces.voxels.size(); ++s) {
    const std::int32_t p = plane_of_surface[s];
    if (p == kNone) continue;
    scene.plane_of_cell_[cell_of_surface[s]] = p;
    auto& plane = scene.planes_[static_cast<std::size_t>(p)];
    plane.voxels += 1;
    plane.area_m2 += surfaces.voxels[s].area_m2;
    material_area[static_cast<std::size_t>(p)][scene.materialOf(cell_of_surface[s])] +=
        surfaces.voxels[s].area_m2;
  }
  for (std::size_t p = 0; p < scene.planes_.size(); ++p) {
    const auto& a = material_area[p];
    scene.planes_[p].material =
        static_cast<std::uint16_t>(std::max_element(a.begin(), a.end()) - a.begin());
  }
  return scene;
}

std::uint16_t AcousticScene::materialOf(std::size_t cell) const {
  const std::uint8_t c = grid_.category(cell);
  return c < kNumCategories ? c : static_cast<std::uint16_t>(kNumCategories);
}

bool AcousticScene::partOfPlane(std::size_t cell, std::int32_t plane) const {
  if (plane == kNone || !grid_.occupied(cell)) return false;
  if (plane_of_cell_[cell] == plane) return true;
  if (plane_of_cell_[cell] != kNone || grid_.onShell(cell)) return false;
  const std::ptrdiff_t strides[6] = {-1,
                                     1,
                                     -grid_.stride(0, 1, 0),
                                     grid_.stride(0, 1, 0),
                                     -grid_.stride(0, 0, 1),
                                     grid_.stride(0, 0, 1)};
  for (const std::ptrdiff_t d : strides) {
    if (plane_of_cell_[static_cast<std::size_t>(static_cast<std::ptrdiff_t>(cell) + d)] == plane)
      return true;
  }
  return false;
}

Eigen::Vector3d AcousticScene::reflectionNormal(std::size_t cell, int axis, int step) const {
  Eigen::Vector3d face = Eigen::Vector3d::Zero();
  face[axis] = -step;
  if (const std::int32_t p = plane_of_cell_[cell]; p != kNone) {
    const Eigen::Vector3d& n = planes_[static_cast<std::size_t>(p)].normal;
    if (n.dot(face) >= 0.5) return n;
  }
  if (const std::int32_t s = surface_of_cell_[cell]; s != kNone) {
    const Eigen::Vector3d n = surface_normals_[static_cast<std::size_t>(s)].cast<double>();
    if (n.dot(face) >= 0.9) return n;
  }
  return face;
}

Eigen::Vector3d AcousticScene::gridCoordinates(const Eigen::Vector3d& p_W) const {
  return (p_W - origin_m_) / grid_.resolution_m();
}

bool AcousticScene::cellOfPoint(const Eigen::Vector3d& p_W, std::size_t& cell) const {
  const Eigen::Vector3d g = gridCoordinates(p_W);
  if (!g.allFinite()) return false;
  const Eigen::Vector3d f = g.array().floor();
  if ((f.array() < 0).any() || f.x() >= grid_.nx() || f.y() >= grid_.ny() || f.z() >= grid_.nz())
    return false;
  cell = grid_.index(static_cast<int>(f.x()), static_cast<int>(f.y()), static_cast<int>(f.z()));
  return true;
}

Eigen::Vector3d AcousticScene::cellCenter(std::size_t cell) const {
  const auto c = grid_.cellOf(cell);
  return origin_m_ + (Eigen::Vector3d(c[0], c[1], c[2]) + Eigen::Vector3d::Constant(0.5)) *
                         grid_.resolution_m();
}

GridHit AcousticScene::trace(const Eigen::Vector3d& origin_W, const Eigen::Vector3d& dir,
                             std::size_t start_cell, double max_distance_m) const {
  // Amanatides & Woo over the dense grid, with jumps through open space (clearance_);
  // distances in metres along the unit direction.
  const double res = grid_.resolution_m();
  const auto c0 = grid_.cellOf(start_cell);
  int c[3] = {c0[0], c0[1], c0[2]};
  const int dims[3] = {grid_.nx(), grid_.ny(), grid_.nz()};
  int step[3];
  double t_max[3], t_delta[3];
  std::ptrdiff_t stride[3] = {grid_.stride(1, 0, 0), grid_.stride(0, 1, 0), grid_.stride(0, 0, 1)};
  constexpr double kInf = std::numeric_limits<double>::infinity();
  // Distances to the next cell boundary on each axis from grid coordinates g in cell c.
  const auto boundaries = [&](const Eigen::Vector3d& g, double t) {
    for (int a = 0; a < 3; ++a) {
      if (step[a] > 0) {
        t_max[a] = t + std::max(0.0, (c[a] + 1 - g[a]) * t_delta[a]);
      } else if (step[a] < 0) {
        t_max[a] = t + std::max(0.0, (g[a] - c[a]) * t_delta[a]);
      }
    }
  };
  for (int a = 0; a < 3; ++a) {
    step[a] = dir[a] > 0 ? 1 : dir[a] < 0 ? -1 : 0;
    t_delta[a] = step[a] != 0 ? res / std::abs(dir[a]) : kInf;
    t_max[a] = kInf;
  }
  std::ptrdiff_t signed_stride[3];
  for (int a = 0; a < 3; ++a) signed_stride[a] = stride[a] * step[a];
  boundaries(gridCoordinates(origin_W), 0.0);
  GridHit hit;
  std::size_t cell = start_cell;
  double t_now = 0.0;  // distance at which the ray is in `cell`
  const auto& states = grid_.states();
  for (;;) {
    // Open space: every cell within clearance - 1 of this one is air, so the ray may move
    // clearance - 2 cells in any direction (one less: it may sit on the cell's far boundary).
    if (const int clear = clearance_[cell]; clear >= 3) {
      const double jump = (clear - 2) * res;
      if (t_now + jump >= max_distance_m) {
        hit.distance_m = max_distance_m;
        hit.before = cell;
        return hit;
      }
      t_now += jump;
      const Eigen::Vector3d g = gridCoordinates(origin_W + t_now * dir);
      for (int k = 0; k < 3; ++k) c[k] = static_cast<int>(std::floor(g[k]));
      cell = grid_.index(c[0], c[1], c[2]);
      boundaries(g, t_now);
    }
    const int a =
        t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
    const double t = t_max[a];
    if (t > max_distance_m) {
      hit.distance_m = max_distance_m;
      hit.before = cell;
      return hit;
    }
    c[a] += step[a];
    // The padding shell is the outside of the map: a ray there has left the room.
    if (c[a] <= 0 || c[a] >= dims[a] - 1) {
      hit.escaped = true;
      hit.distance_m = t;
      hit.before = cell;
      return hit;
    }
    const auto next =
        static_cast<std::size_t>(static_cast<std::ptrdiff_t>(cell) + signed_stride[a]);
    if (states[next] == acoustics::OccupancyGrid::kOccupied) {
      hit.hit = true;
      hit.distance_m = t;
      hit.cell = next;
      hit.before = cell;
      hit.axis = a;
      hit.step = step[a];
      return hit;
    }
    cell = next;
    t_now = t;
    t_max[a] += t_delta[a];
  }
}

bool AcousticScene::inFrontOfSurface(std::size_t cell, const Eigen::Vector3d& p_W) const {
  const auto inFront = [&](std::int32_t plane) {
    const ScenePlane& q = planes_[static_cast<std::size_t>(plane)];
    return q.normal.dot(p_W) - q.offset_m >= -1e-9;
  };
  if (const std::int32_t p = plane_of_cell_[cell]; p != kNone) return inFront(p);
  if (grid_.onShell(cell)) return false;
  const std::ptrdiff_t strides[6] = {-1,
                                     1,
                                     -grid_.stride(0, 1, 0),
                                     grid_.stride(0, 1, 0),
                                     -grid_.stride(0, 0, 1),
                                     grid_.stride(0, 0, 1)};
  bool any = false;
  for (const std::ptrdiff_t d : strides) {
    const std::int32_t p =
        plane_of_cell_[static_cast<std::size_t>(static_cast<std::ptrdiff_t>(cell) + d)];
    if (p == kNone) continue;
    if (!inFront(p)) return false;
    any = true;
  }
  return any;
}

bool AcousticScene::segmentClear(const Eigen::Vector3d& a_W, const Eigen::Vector3d& b_W,
                                 std::int32_t plane_a, std::int32_t plane_b) const {
  const Eigen::Vector3d ab = b_W - a_W;
  const double length = ab.norm();
  if (length <= 0) return true;
  std::size_t cell = 0;
  if (!cellOfPoint(a_W, cell)) return false;
  const Eigen::Vector3d dir = ab / length;
  const double res = grid_.resolution_m();
  // An occupied cell lets the segment through if it is part of an end's surface, or if the
  // segment stays in front of the surface through it: the half voxel in front of a surface is
  // air (acoustic_scene.hpp), and paths near a corner run there.
  const auto passable = [&](std::size_t i, double t) {
    if (!grid_.occupied(i) || partOfPlane(i, plane_a) || partOfPlane(i, plane_b)) return true;
    return inFrontOfSurface(i, a_W + t * dir) &&
           inFrontOfSurface(i, a_W + std::min(length, t + res) * dir);
  };
  if (!passable(cell, 0.0)) return false;
  Eigen::Vector3d origin = a_W;
  double travelled = 0.0;
  for (;;) {
    const GridHit h = trace(origin, dir, cell, length - travelled);
    // Leaving the grid only at the end is no obstacle: a surface at the outer face of the map's
    // boundary layer (its position in the voxel) puts the end there.
    if (!h.hit) return !h.escaped || h.distance_m >= length - travelled - 1e-9 * res;
    travelled += h.distance_m;
    if (!passable(h.cell, travelled)) return false;
    origin = a_W + travelled * dir;
    cell = h.cell;
  }
}

}  // namespace sonomap::simulation
