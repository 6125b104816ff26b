#include "sonomap/acoustics/surface_analysis.hpp"

#include <bit>
#include <cmath>

#include <Eigen/Eigenvalues>

namespace sonomap::acoustics {

namespace {

struct Offset {
  int dx, dy, dz;
  std::ptrdiff_t stride;
};

// Unit normal of a voxel from the directions of its free faces (the fallback of the PCA).
Eigen::Vector3d exposureDirection(std::uint8_t mask) {
  Eigen::Vector3d d = Eigen::Vector3d::Zero();
  for (int f = 0; f < 6; ++f) {
    if (mask & (1u << f))
      d += Eigen::Vector3d(kFaceDirections[f][0], kFaceDirections[f][1], kFaceDirections[f][2]);
  }
  return d;
}

}  // namespace

SurfaceSummary analyzeSurfaces(const OccupancyGrid& g, const SurfaceOptions& options) {
  SurfaceSummary out;
  const double res = g.resolution_m();
  out.resolution_m = res;
  const auto& states = g.states();
  std::array<std::ptrdiff_t, 6> face_stride{};
  for (int f = 0; f < 6; ++f)
    face_stride[f] = g.stride(kFaceDirections[f][0], kFaceDirections[f][1], kFaceDirections[f][2]);

  // Pass 1: exposure masks. Occupied voxels never lie on the padding shell, so i + stride is valid.
  std::vector<std::uint8_t> exposure(states.size(), 0);
  std::vector<std::size_t> cells;
  for (std::size_t i = 0; i < states.size(); ++i) {
    if (states[i] != OccupancyGrid::kOccupied) continue;
    std::uint8_t mask = 0;
    for (int f = 0; f < 6; ++f) {
      if (states[static_cast<std::size_t>(static_cast<std::ptrdiff_t>(i) + face_stride[f])] ==
          OccupancyGrid::kFree) {
        mask |= static_cast<std::uint8_t>(1u << f);
      }
    }
    if (mask) {
      exposure[i] = mask;
      cells.push_back(i);
    }
  }

  // Offsets of the normal neighbourhood (a ball of surface voxels).
  const double r = std::max(1.0, options.normal_radius_voxels);
  const int ri = static_cast<int>(std::floor(r));
  std::vector<Offset> offsets;
  for (int dz = -ri; dz <= ri; ++dz)
    for (int dy = -ri; dy <= ri; ++dy)
      for (int dx = -ri; dx <= ri; ++dx)
        if (dx * dx + dy * dy + dz * dz <= r * r)
          offsets.push_back({dx, dy, dz, g.stride(dx, dy, dz)});

  out.voxels.reserve(cells.size());
  for (const std::size_t i : cells) {
    const std::uint8_t mask = exposure[i];
    const auto c = g.cellOf(i);
    const bool near_edge = c[0] < ri || c[1] < ri || c[2] < ri || c[0] >= g.nx() - ri ||
                           c[1] >= g.ny() - ri || c[2] >= g.nz() - ri;
    // Local plane fit (PCA) over the surface voxels nearby whose exposure shares a bit with
    // `filter`. Per face, the filter is that face's direction: the floor next to a wall (exposed
    // up vs. sideways) stays out of the wall's fit, and so does the top of a table out of its
    // sides', so edges keep exact normals; the steps of a tilted plane share the direction and
    // stay in. Degenerate fits (fewer than 3 voxels, or a line) return false.
    const auto fit = [&](std::uint8_t filter, Eigen::Vector3d& normal_out) -> bool {
      // Integer moments of the offsets: exact and cheap.
      int n = 0, sx = 0, sy = 0, sz = 0, sxx = 0, syy = 0, szz = 0, sxy = 0, sxz = 0, syz = 0;
      for (const Offset& o : offsets) {
        if (near_edge && !g.inside(c[0] + o.dx, c[1] + o.dy, c[2] + o.dz)) continue;
        const std::size_t j = static_cast<std::size_t>(static_cast<std::ptrdiff_t>(i) + o.stride);
        if (!(exposure[j] & filter)) continue;
        ++n;
        sx += o.dx;
        sy += o.dy;
        sz += o.dz;
        sxx += o.dx * o.dx;
        syy += o.dy * o.dy;
        szz += o.dz * o.dz;
        sxy += o.dx * o.dy;
        sxz += o.dx * o.dz;
        syz += o.dy * o.dz;
      }
      if (n < 3) return false;
      const double inv_n = 1.0 / n;
      const Eigen::Vector3d mean(sx * inv_n, sy * inv_n, sz * inv_n);
      Eigen::Matrix3d cov;
      cov << sxx * inv_n, sxy * inv_n, sxz * inv_n, sxy * inv_n, syy * inv_n, syz * inv_n,
          sxz * inv_n, syz * inv_n, szz * inv_n;
      cov -= mean * mean.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
      solver.computeDirect(cov);
      if (solver.eigenvalues()[1] < 1e-3) return false;  // a line of voxels
      normal_out = solver.eigenvectors().col(0);
      return true;
    };
    const Eigen::Vector3d towards_free = exposureDirection(mask);
    Eigen::Vector3d normal = towards_free;
    fit(mask, normal);  // keeps the exposure direction when the fit is degenerate
    if (normal.squaredNorm() < 1e-12) normal = Eigen::Vector3d::UnitZ();
    normal.normalize();
    if (normal.dot(towards_free) < 0) normal = -normal;

    // Area: each free face counts its projection onto the surface, |n . e_face| res^2 (a plane
    // at any angle gets its true area; the plain face count would give the staircase area
    // (|nx| + |ny| + |nz|) A). The edge term moves the surface into the occupied layer: a face
    // edge where the free region turns convex (room corners) grows up to the neighbouring
    // surface's position in its voxel (res/2 where unknown), one where it turns concave
    // (furniture edges) shrinks by res/2; on planes they cancel.
    double area = 0;
    for (int f = 0; f < 6; ++f) {
      if (!(mask & (1u << f))) continue;
      const int axis = f / 2;
      // Single-face voxels use the voxel's fit; others fit per face (see above).
      Eigen::Vector3d face_normal = normal;
      if (std::popcount(mask) > 1) {
        Eigen::Vector3d fn;
        if (fit(static_cast<std::uint8_t>(1u << f), fn)) face_normal = fn.normalized();
      }
      double k = 0;
      if (options.edge_offset) {
        for (int other = 0; other < 3; ++other) {
          if (other == axis) continue;
          for (int s = -1; s <= 1; s += 2) {
            const int fe = 2 * other + (s > 0 ? 1 : 0);
            const std::size_t u =
                static_cast<std::size_t>(static_cast<std::ptrdiff_t>(i) + face_stride[fe]);
            const std::size_t w =
                static_cast<std::size_t>(static_cast<std::ptrdiff_t>(u) + face_stride[f]);
            if (states[w] == OccupancyGrid::kOccupied) {
              // Into the neighbouring surface's voxel, up to that surface (half of it where
              // its position is unknown).
              k += 2.0 * (0.5 + s * g.surfaceOffset(w, other));
            } else if (states[u] == OccupancyGrid::kFree) {
              k -= 1;
            }
          }
        }
      }
      area += std::abs(face_normal[axis]) * (1.0 + 0.5 * k);
      ++out.exposed_faces;
    }
    area *= res * res;

    SurfaceVoxel v;
    v.key = g.keyOf(i);
    v.normal = normal.cast<float>();
    v.area_m2 = static_cast<float>(area);
    v.category = g.category(i);
    v.exposed = mask;
    if (v.category < kNumCategories) {
      out.area_by_category_m2[v.category] += area;
    } else {
      out.unknown_area_m2 += area;
    }
    out.total_area_m2 += area;
    out.voxels.push_back(v);
  }
  out.staircase_area_m2 = static_cast<double>(out.exposed_faces) * res * res;
  return out;
}

std::vector<std::uint8_t> enclosedInterior(const OccupancyGrid& g) {
  const auto& states = g.states();
  // 1 = outside, then: 0 = interior candidate, 2 = enclosed unknown pocket not touching free
  // space (the inside of a scanned cabinet, a wall cavity): solid, not room. Only the enclosed
  // unknown cells need a fill (usually few); enclosed free cells are interior by definition.
  std::vector<std::uint8_t> region = g.outside();
  const std::ptrdiff_t strides[6] = {
      -1, 1, -g.stride(0, 1, 0), g.stride(0, 1, 0), -g.stride(0, 0, 1), g.stride(0, 0, 1)};
  std::vector<std::uint8_t> seen(states.size(), 0);
  std::vector<std::uint32_t> component, stack;
  for (std::size_t i = 0; i < states.size(); ++i) {
    if (states[i] != OccupancyGrid::kUnknown || region[i] || seen[i]) continue;
    component.clear();
    bool touches_free = false;
    seen[i] = 1;
    stack.assign(1, static_cast<std::uint32_t>(i));
    while (!stack.empty()) {
      const std::size_t j = stack.back();
      stack.pop_back();
      component.push_back(static_cast<std::uint32_t>(j));
      for (const std::ptrdiff_t d : strides) {
        const auto k = static_cast<std::size_t>(static_cast<std::ptrdiff_t>(j) + d);
        if (states[k] == OccupancyGrid::kFree) touches_free = true;
        if (states[k] == OccupancyGrid::kUnknown && !region[k] && !seen[k]) {
          seen[k] = 1;
          stack.push_back(static_cast<std::uint32_t>(k));
        }
      }
    }
    if (!touches_free) {
      for (auto j : component) region[j] = 2;
    }
  }
  for (std::size_t i = 0; i < states.size(); ++i) {
    region[i] = region[i] == 0 && states[i] != OccupancyGrid::kOccupied;
  }
  return region;
}

namespace {
constexpr double kMinEnclosedShareOfFree = 0.5;
}  // namespace

VolumeSummary analyzeVolume(const OccupancyGrid& g) {
  VolumeSummary out;
  const double res3 = g.resolution_m() * g.resolution_m() * g.resolution_m();
  const auto& states = g.states();
  std::size_t free_voxels = 0;
  for (auto s : states) free_voxels += s == OccupancyGrid::kFree;
  out.observed_free_m3 = static_cast<double>(free_voxels) * res3;

  const std::vector<std::uint8_t> interior = enclosedInterior(g);
  std::array<std::ptrdiff_t, 6> face_stride{};
  for (int f = 0; f < 6; ++f)
    face_stride[f] = g.stride(kFaceDirections[f][0], kFaceDirections[f][1], kFaceDirections[f][2]);
  // The boundary layer's share of the room: per face towards the interior, the part of the
  // occupied voxel between its surface and that face (1/2 where the position is unknown: the
  // surface in the middle of the layer).
  double boundary_voxels = 0.0;
  for (std::size_t i = 0; i < states.size(); ++i) {
    if (interior[i]) {
      ++out.interior_voxels;
    } else if (states[i] == OccupancyGrid::kOccupied) {
      for (int f = 0; f < 6; ++f) {
        if (!interior[static_cast<std::size_t>(static_cast<std::ptrdiff_t>(i) + face_stride[f])])
          continue;
        ++out.interior_faces;
        const int axis = f / 2, sign = kFaceDirections[f][axis];
        boundary_voxels += 0.5 - sign * g.surfaceOffset(i, axis);
      }
    }
  }
  if (out.interior_voxels > 0) {
    out.enclosed_m3 = (static_cast<double>(out.interior_voxels) + boundary_voxels) * res3;
  }
  // A closed room holds most of the free space seen; a small closed pocket (inside a chair, a
  // cabinet seen through a gap) in an open map is not the room.
  if (out.enclosed_m3 > 0.0 && out.enclosed_m3 >= kMinEnclosedShareOfFree * out.observed_free_m3) {
    out.method = VolumeMethod::kEnclosed;
    out.volume_m3 = out.enclosed_m3;
  } else {
    out.method = VolumeMethod::kObservedFree;
    out.volume_m3 = out.observed_free_m3;
  }
  return out;
}

}  // namespace sonomap::acoustics
