#include "sonomap/render/map_view.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <unordered_set>

#include <Eigen/Eigenvalues>

#include "sonomap/map/voxel_map.hpp"

namespace sonomap::render {

namespace {

using Clock = std::chrono::steady_clock;

/// Faces are clipped at this distance in front of the camera (z in the camera frame), so a view
/// from inside the room still shows the surfaces right beside the eye.
constexpr double kNearPlaneM = 0.01;

/// A convex polygon: a face quad, or up to one vertex more once clipped by the near plane.
struct Polygon {
  std::array<Eigen::Vector3d, 5> v;
  int n = 0;
};

/// The part of the camera-frame quad `q` with z >= kNearPlaneM (Sutherland-Hodgman, one plane).
Polygon clipNear(const std::array<Eigen::Vector3d, 4>& q) {
  Polygon out;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d& a = q[static_cast<std::size_t>(i)];
    const Eigen::Vector3d& b = q[static_cast<std::size_t>((i + 1) & 3)];
    const bool a_in = a.z() >= kNearPlaneM;
    const bool b_in = b.z() >= kNearPlaneM;
    if (a_in) out.v[static_cast<std::size_t>(out.n++)] = a;
    if (a_in != b_in) {
      const double t = (kNearPlaneM - a.z()) / (b.z() - a.z());
      Eigen::Vector3d p = a + t * (b - a);
      p.z() = kNearPlaneM;  // exactly on the plane despite rounding
      out.v[static_cast<std::size_t>(out.n++)] = p;
    }
  }
  return out;
}

struct DrawnVoxel {
  map::VoxelKey key;
  Rgb8 color;
  std::uint8_t category;
};

/// Which keys are drawn: a dense bit grid over the drawn voxels' key box, or a hash set when that
/// box is too large (scattered outliers).
class KeySet {
 public:
  explicit KeySet(const std::vector<DrawnVoxel>& voxels) {
    if (voxels.empty()) return;
    lo_ = hi_ = voxels.front().key;
    for (const auto& v : voxels) {
      lo_ = {std::min(lo_.x, v.key.x), std::min(lo_.y, v.key.y), std::min(lo_.z, v.key.z)};
      hi_ = {std::max(hi_.x, v.key.x), std::max(hi_.y, v.key.y), std::max(hi_.z, v.key.z)};
    }
    nx_ = static_cast<std::int64_t>(hi_.x) - lo_.x + 1;
    ny_ = static_cast<std::int64_t>(hi_.y) - lo_.y + 1;
    const std::int64_t nz = static_cast<std::int64_t>(hi_.z) - lo_.z + 1;
    const std::int64_t cells = nx_ * ny_ * nz;
    dense_ = cells <= (std::int64_t{1} << 31);
    if (dense_) {
      bits_.assign(static_cast<std::size_t>((cells + 63) / 64), 0);
      for (const auto& v : voxels) {
        const std::int64_t i = index(v.key);
        bits_[static_cast<std::size_t>(i >> 6)] |= std::uint64_t{1} << (i & 63);
      }
    } else {
      set_.reserve(voxels.size());
      for (const auto& v : voxels) set_.insert(v.key);
    }
  }

  [[nodiscard]] bool contains(const map::VoxelKey& k) const {
    if (k.x < lo_.x || k.y < lo_.y || k.z < lo_.z || k.x > hi_.x || k.y > hi_.y || k.z > hi_.z) {
      return false;
    }
    if (!dense_) return set_.count(k) != 0;
    const std::int64_t i = index(k);
    return (bits_[static_cast<std::size_t>(i >> 6)] >> (i & 63)) & 1u;
  }

 private:
  [[nodiscard]] std::int64_t index(const map::VoxelKey& k) const {
    return (static_cast<std::int64_t>(k.z) - lo_.z) * nx_ * ny_ +
           (static_cast<std::int64_t>(k.y) - lo_.y) * nx_ +
           (static_cast<std::int64_t>(k.x) - lo_.x);
  }

  map::VoxelKey lo_;
  map::VoxelKey hi_{-1, -1, -1};
  std::int64_t nx_ = 0;
  std::int64_t ny_ = 0;
  bool dense_ = true;
  std::vector<std::uint64_t> bits_;
  std::unordered_set<map::VoxelKey, map::VoxelKeyHash> set_;
};

/// Z-buffered polygon rasterizer: pixel centers inside the convex, projected polygon, inclusive
/// edges, inverse depth interpolated affinely in screen space (exact for a planar face).
class Rasterizer {
 public:
  Rasterizer(MapRender& out) : out_(out), w_(out.image.width()), h_(out.image.height()) {
    inv_depth_.assign(static_cast<std::size_t>(w_) * h_, 0.0f);
  }

  /// Vertices in pixels (x, y) with inverse depth.
  void drawPolygon(const Polygon& poly, Rgb8 color, std::uint8_t category) {
    const auto& v = poly.v;
    const int n = poly.n;
    if (n < 3) return;
    double min_x = v[0].x();
    double max_x = min_x;
    double min_y = v[0].y();
    double max_y = min_y;
    for (int i = 1; i < n; ++i) {
      min_x = std::min(min_x, v[i].x());
      max_x = std::max(max_x, v[i].x());
      min_y = std::min(min_y, v[i].y());
      max_y = std::max(max_y, v[i].y());
    }
    const int x0 = std::max(0, static_cast<int>(std::ceil(min_x - 0.5)));
    const int x1 = std::min(w_ - 1, static_cast<int>(std::floor(max_x - 0.5)));
    const int y0 = std::max(0, static_cast<int>(std::ceil(min_y - 0.5)));
    const int y1 = std::min(h_ - 1, static_cast<int>(std::floor(max_y - 0.5)));
    if (x0 > x1 || y0 > y1) return;

    // Signed area (shoelace) fixes the orientation of the edge functions.
    double area2 = 0.0;
    for (int i = 0; i < n; ++i) {
      const auto& a = v[static_cast<std::size_t>(i)];
      const auto& b = v[static_cast<std::size_t>((i + 1) % n)];
      area2 += a.x() * b.y() - b.x() * a.y();
    }
    if (std::abs(area2) < 1e-12) return;
    const double sign = area2 > 0.0 ? 1.0 : -1.0;
    // Edge i: E(x, y) = A x + B y + C >= 0 inside.
    std::array<double, 5> ea{};
    std::array<double, 5> eb{};
    std::array<double, 5> ec{};
    for (int i = 0; i < n; ++i) {
      const auto& a = v[static_cast<std::size_t>(i)];
      const auto& b = v[static_cast<std::size_t>((i + 1) % n)];
      ea[static_cast<std::size_t>(i)] = sign * (a.y() - b.y());
      eb[static_cast<std::size_t>(i)] = sign * (b.x() - a.x());
      ec[static_cast<std::size_t>(i)] = sign * (a.x() * b.y() - a.y() * b.x());
    }
    // Inverse depth plane d = P x + Q y + R through v0 and the two vertices that span the widest
    // triangle with it (a clipped polygon can have nearly collinear neighbours).
    Eigen::Vector3d e1 = v[1] - v[0];
    Eigen::Vector3d e2 = v[2] - v[0];
    double det = e1.x() * e2.y() - e1.y() * e2.x();
    for (int i = 1; i + 1 < n; ++i) {
      const Eigen::Vector3d a = v[static_cast<std::size_t>(i)] - v[0];
      const Eigen::Vector3d b = v[static_cast<std::size_t>(i + 1)] - v[0];
      const double d = a.x() * b.y() - a.y() * b.x();
      if (std::abs(d) > std::abs(det)) {
        e1 = a;
        e2 = b;
        det = d;
      }
    }
    double dp = 0.0;
    double dq = 0.0;
    if (std::abs(det) > 1e-12) {
      dp = (e1.z() * e2.y() - e2.z() * e1.y()) / det;
      dq = (e2.z() * e1.x() - e1.z() * e2.x()) / det;
    }
    const double dr = v[0].z() - dp * v[0].x() - dq * v[0].y();

    for (int y = y0; y <= y1; ++y) {
      const double py = y + 0.5;
      const double fx = x0 + 0.5;
      std::array<double, 5> e{};
      for (int i = 0; i < n; ++i) {
        const auto k = static_cast<std::size_t>(i);
        e[k] = ea[k] * fx + eb[k] * py + ec[k];
      }
      double depth = dp * fx + dq * py + dr;
      const std::size_t row = static_cast<std::size_t>(y) * w_;
      for (int x = x0; x <= x1; ++x) {
        bool inside = true;
        for (int i = 0; i < n; ++i) inside = inside && e[static_cast<std::size_t>(i)] >= 0.0;
        if (inside) {
          const std::size_t p = row + static_cast<std::size_t>(x);
          const float d = static_cast<float>(depth);
          if (d > inv_depth_[p]) {
            inv_depth_[p] = d;
            out_.image[p] = color;
            out_.category[p] = category;
            out_.covered[p] = 1;
          }
        }
        for (int i = 0; i < n; ++i)
          e[static_cast<std::size_t>(i)] += ea[static_cast<std::size_t>(i)];
        depth += dp;
      }
    }
  }

 private:
  MapRender& out_;
  int w_;
  int h_;
  std::vector<float> inv_depth_;
};

Rgb8 scaled(Rgb8 c, float s) {
  const auto f = [s](std::uint8_t v) {
    return static_cast<std::uint8_t>(std::clamp(std::lround(static_cast<float>(v) * s), 0L, 255L));
  };
  return {f(c.r), f(c.g), f(c.b)};
}

}  // namespace

bool MapViewOptions::visible(const map::VoxelView& voxel, const Eigen::Vector3d& center_W) const {
  if (!std::isnan(hide_above_m) && center_W.dot(up_W.normalized()) > hide_above_m) return false;
  if (!hide_categories.empty()) {
    const std::uint8_t m = voxel.material();
    if (std::find(hide_categories.begin(), hide_categories.end(), m) != hide_categories.end()) {
      return false;
    }
  }
  return true;
}

Expected<MapRender> renderMapView(const map::VoxelMap& map, const Camera& camera,
                                  const MapViewOptions& options) {
  const auto start = Clock::now();
  auto frame_or = cameraFrame(camera);
  if (!frame_or) return frame_or.error();
  const CameraFrame& frame = *frame_or;
  if (!(options.ambient >= 0.0f && options.ambient <= 1.0f)) {
    return makeError("map view: ambient {} must be in [0, 1]", options.ambient);
  }
  if (!options.light_C.allFinite() || options.light_C.norm() < 1e-12) {
    return makeError("map view: light direction must be finite and non-zero");
  }
  if (!options.up_W.allFinite() || options.up_W.norm() < 1e-12) {
    return makeError("map view: up vector must be finite and non-zero");
  }

  MapRender out;
  out.image = Image<Rgb8>(camera.width_px, camera.height_px, options.background);
  out.category = Image<std::uint8_t>(camera.width_px, camera.height_px, kUnknownLabel);
  out.covered = Image<std::uint8_t>(camera.width_px, camera.height_px, 0);

  // The voxels to draw with their base color.
  std::vector<DrawnVoxel> voxels;
  map.forEachOccupied([&](const map::VoxelView& v) {
    const Eigen::Vector3d c = map.centerOf(v.key);
    if (!options.visible(v, c)) {
      ++out.stats.hidden_voxels;
      return;
    }
    const std::uint8_t category = v.material();
    Rgb8 color;
    if (options.mode == MapColoring::kMaterial) {
      color = category < kNumCategories ? categoryColor(category) : options.unknown_color;
    } else {
      color = v.attributes ? v.color() : options.unknown_color;
    }
    voxels.push_back({v.key, color, category});
    ++out.stats.category_voxels[category < kNumCategories ? category : kNumCategories];
  });
  out.stats.drawn_voxels = voxels.size();
  const KeySet drawn(voxels);

  // Per face direction (2 * axis + (1 for +)): normal, corner offsets, shade.
  const double h = 0.5 * map.resolution_m();
  const Eigen::Vector3d light = options.light_C.normalized();
  std::array<Eigen::Vector3d, 8> corner_C;  // cube corner offsets in the camera frame
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d o((i & 1) ? h : -h, (i & 2) ? h : -h, (i & 4) ? h : -h);
    corner_C[static_cast<std::size_t>(i)] = frame.R_C_W * o;
  }
  std::array<std::array<int, 4>, 6> face_corners{};
  std::array<float, 6> shade{};
  std::array<Eigen::Vector3d, 6> normal_W;
  for (int f = 0; f < 6; ++f) {
    const int axis = f / 2;
    const int side = f & 1;
    const int b = (axis + 1) % 3;
    const int c = (axis + 2) % 3;
    const int cycle[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    for (int k = 0; k < 4; ++k) {
      face_corners[static_cast<std::size_t>(f)][static_cast<std::size_t>(k)] =
          (side << axis) | (cycle[k][0] << b) | (cycle[k][1] << c);
    }
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    n[axis] = side ? 1.0 : -1.0;
    normal_W[static_cast<std::size_t>(f)] = n;
    const double lambert = std::max(0.0, (frame.R_C_W * n).dot(light));
    shade[static_cast<std::size_t>(f)] =
        options.shading ? options.ambient + (1.0f - options.ambient) * static_cast<float>(lambert)
                        : 1.0f;
  }

  Rasterizer raster(out);
  const double res = map.resolution_m();
  for (const DrawnVoxel& v : voxels) {
    const Eigen::Vector3d center_W = map.centerOf(v.key);
    const Eigen::Vector3d center_C = frame.toCamera(center_W);
    // Whole voxel behind the near plane or far outside: nothing to draw.
    if (center_C.z() + 2.0 * res < kNearPlaneM) continue;
    const Eigen::Vector3d to_eye = frame.eye_W - center_W;
    for (int f = 0; f < 6; ++f) {
      const auto fi = static_cast<std::size_t>(f);
      const Eigen::Vector3d& n = normal_W[fi];
      // Back face: the eye is not on the outer side of the face plane.
      if (to_eye.dot(n) <= h) continue;
      map::VoxelKey nk = v.key;
      if (f / 2 == 0) nk.x += (f & 1) ? 1 : -1;
      if (f / 2 == 1) nk.y += (f & 1) ? 1 : -1;
      if (f / 2 == 2) nk.z += (f & 1) ? 1 : -1;
      if (drawn.contains(nk)) continue;
      std::array<Eigen::Vector3d, 4> quad_C;
      for (int k = 0; k < 4; ++k) {
        quad_C[static_cast<std::size_t>(k)] =
            center_C +
            corner_C[static_cast<std::size_t>(face_corners[fi][static_cast<std::size_t>(k)])];
      }
      Polygon poly = clipNear(quad_C);
      if (poly.n < 3) continue;  // the face is wholly behind the near plane
      for (int k = 0; k < poly.n; ++k) {
        Eigen::Vector3d& p = poly.v[static_cast<std::size_t>(k)];
        const double iz = 1.0 / p.z();
        p = Eigen::Vector3d(frame.cx_px + frame.focal_px * p.x() * iz,
                            frame.cy_px + frame.focal_px * p.y() * iz, iz);
      }
      ++out.stats.faces;
      raster.drawPolygon(poly, scaled(v.color, shade[fi]), v.category);
    }
  }
  for (std::size_t i = 0; i < out.covered.size(); ++i) out.stats.covered_pixels += out.covered[i];
  out.stats.milliseconds = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return out;
}

std::optional<Eigen::Vector3d> estimateUpAxis(const map::VoxelMap& map) {
  constexpr std::size_t kMinVoxels = 50;
  std::array<Eigen::Vector3d, 2> sum{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  std::array<Eigen::Matrix3d, 2> sq{Eigen::Matrix3d::Zero(), Eigen::Matrix3d::Zero()};
  std::array<std::size_t, 2> count{};
  Eigen::Vector3d all = Eigen::Vector3d::Zero();
  std::size_t all_count = 0;
  map.forEachOccupied([&](const map::VoxelView& v) {
    const Eigen::Vector3d c = map.centerOf(v.key);
    all += c;
    ++all_count;
    const std::uint8_t m = v.material();
    const int i = m == static_cast<std::uint8_t>(Category::kFloor)     ? 0
                  : m == static_cast<std::uint8_t>(Category::kCeiling) ? 1
                                                                       : -1;
    if (i < 0) return;
    const auto ii = static_cast<std::size_t>(i);
    sum[ii] += c;
    sq[ii] += c * c.transpose();
    ++count[ii];
  });
  const std::size_t i = count[0] >= kMinVoxels ? 0 : (count[1] >= kMinVoxels ? 1 : 2);
  if (i == 2) return std::nullopt;
  const double n = static_cast<double>(count[i]);
  const Eigen::Vector3d mean = sum[i] / n;
  const Eigen::Matrix3d cov = sq[i] / n - mean * mean.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
  Eigen::Vector3d normal = solver.eigenvectors().col(0).normalized();  // smallest eigenvalue
  const Eigen::Vector3d toward_rest = all / static_cast<double>(all_count) - mean;
  // Floor: up points towards the rest of the room; ceiling: away from it.
  if ((normal.dot(toward_rest) < 0.0) == (i == 0)) normal = -normal;
  return normal;
}

}  // namespace sonomap::render
