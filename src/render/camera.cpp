#include "sonomap/render/camera.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <Eigen/Geometry>

#include "sonomap/map/voxel_map.hpp"
#include "sonomap/render/map_view.hpp"

namespace sonomap::render {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr int kMaxImageSide = 16384;

Status validateSize(int width_px, int height_px) {
  if (width_px < 1 || height_px < 1 || width_px > kMaxImageSide || height_px > kMaxImageSide) {
    return makeError("camera: image size {}x{} px must be 1..{} px per side", width_px, height_px,
                     kMaxImageSide);
  }
  return {};
}

/// Unit forward, right, down of a look-at camera (caller validated).
void basis(const Eigen::Vector3d& forward_unnormalized, const Eigen::Vector3d& up,
           Eigen::Vector3d& forward, Eigen::Vector3d& right, Eigen::Vector3d& down) {
  forward = forward_unnormalized.normalized();
  right = forward.cross(up).normalized();
  down = forward.cross(right);
}

/// Horizontal unit vectors orthogonal to `up` (e1 ~ x projected, e2 = up x e1).
void horizontalAxes(const Eigen::Vector3d& up, Eigen::Vector3d& e1, Eigen::Vector3d& e2) {
  Eigen::Vector3d ref = Eigen::Vector3d::UnitX();
  if (std::abs(up.dot(ref)) > 0.9) ref = Eigen::Vector3d::UnitY();
  e1 = (ref - up * up.dot(ref)).normalized();
  e2 = up.cross(e1);
}

Eigen::Vector3d orbitDirection(const Eigen::Vector3d& up, double azimuth_deg,
                               double elevation_deg) {
  Eigen::Vector3d e1;
  Eigen::Vector3d e2;
  horizontalAxes(up, e1, e2);
  const double az = azimuth_deg * kDegToRad;
  const double el = elevation_deg * kDegToRad;
  // From the target towards the eye.
  return (std::cos(el) * (std::cos(az) * e1 + std::sin(az) * e2) + std::sin(el) * up).normalized();
}

}  // namespace

Status Camera::validate() const {
  if (!eye_W.allFinite() || !target_W.allFinite() || !up_W.allFinite()) {
    return makeError("camera: eye, target and up must be finite");
  }
  const Eigen::Vector3d view = target_W - eye_W;
  if (view.norm() < 1e-9) {
    return makeError("camera: eye and target are the same point ({}, {}, {})", eye_W.x(), eye_W.y(),
                     eye_W.z());
  }
  if (up_W.norm() < 1e-12) return makeError("camera: up vector is zero");
  if (view.normalized().cross(up_W.normalized()).norm() < 1e-6) {
    return makeError("camera: up vector is parallel to the viewing direction");
  }
  if (!(vertical_fov_deg > 0.0 && vertical_fov_deg < 170.0)) {
    return makeError("camera: vertical field of view {} deg must be in (0, 170)", vertical_fov_deg);
  }
  return validateSize(width_px, height_px);
}

std::optional<Eigen::Vector2d> CameraFrame::project(const Eigen::Vector3d& p_W) const {
  const Eigen::Vector3d p_C = toCamera(p_W);
  if (!(p_C.z() > 1e-9)) return std::nullopt;
  return Eigen::Vector2d(cx_px + focal_px * p_C.x() / p_C.z(),
                         cy_px + focal_px * p_C.y() / p_C.z());
}

Expected<CameraFrame> cameraFrame(const Camera& camera) {
  if (Status s = camera.validate(); !s) return s.error();
  Eigen::Vector3d forward;
  Eigen::Vector3d right;
  Eigen::Vector3d down;
  basis(camera.target_W - camera.eye_W, camera.up_W.normalized(), forward, right, down);
  CameraFrame frame;
  frame.R_C_W.row(0) = right.transpose();
  frame.R_C_W.row(1) = down.transpose();
  frame.R_C_W.row(2) = forward.transpose();
  frame.eye_W = camera.eye_W;
  frame.focal_px = 0.5 * static_cast<double>(camera.height_px) /
                   std::tan(0.5 * camera.vertical_fov_deg * kDegToRad);
  frame.cx_px = 0.5 * static_cast<double>(camera.width_px);
  frame.cy_px = 0.5 * static_cast<double>(camera.height_px);
  return frame;
}

Camera orbitCamera(const Eigen::Vector3d& target_W, const OrbitView& view, int width_px,
                   int height_px, double vertical_fov_deg, const Eigen::Vector3d& up_W) {
  Camera camera;
  const Eigen::Vector3d up = up_W.norm() > 1e-12 ? up_W.normalized() : Eigen::Vector3d::UnitZ();
  camera.target_W = target_W;
  camera.eye_W =
      target_W + view.distance_m * orbitDirection(up, view.azimuth_deg, view.elevation_deg);
  camera.up_W = up;
  // Straight down (or up): keep the image's "up" along the horizontal azimuth direction.
  if (std::abs(std::abs(view.elevation_deg) - 90.0) < 1e-3) {
    Eigen::Vector3d e1;
    Eigen::Vector3d e2;
    horizontalAxes(up, e1, e2);
    const double az = view.azimuth_deg * kDegToRad;
    camera.up_W = -(std::cos(az) * e1 + std::sin(az) * e2);
  }
  camera.vertical_fov_deg = vertical_fov_deg;
  camera.width_px = width_px;
  camera.height_px = height_px;
  return camera;
}

Expected<Camera> defaultMapCamera(const map::VoxelMap& map, int width_px, int height_px,
                                  double azimuth_deg, double elevation_deg) {
  MapViewOptions view;
  if (const auto up = estimateUpAxis(map)) view.up_W = *up;
  return defaultMapCamera(map, width_px, height_px, OrbitView{azimuth_deg, elevation_deg, 0.0},
                          view);
}

Expected<Camera> defaultMapCamera(const map::VoxelMap& map, int width_px, int height_px,
                                  const OrbitView& orbit, const MapViewOptions& view,
                                  double vertical_fov_deg, double margin) {
  if (Status s = validateSize(width_px, height_px); !s) return s.error();
  if (!std::isfinite(orbit.azimuth_deg) ||
      !(orbit.elevation_deg >= -90.0 && orbit.elevation_deg <= 90.0)) {
    return makeError(
        "camera: view azimuth {} deg / elevation {} deg: elevation must be in [-90, 90]",
        orbit.azimuth_deg, orbit.elevation_deg);
  }
  if (!(vertical_fov_deg > 0.0 && vertical_fov_deg < 170.0)) {
    return makeError("camera: vertical field of view {} deg must be in (0, 170)", vertical_fov_deg);
  }
  if (!(margin >= 0.0 && margin < 0.9))
    return makeError("camera: margin {} must be in [0, 0.9)", margin);
  if (!view.up_W.allFinite() || view.up_W.norm() < 1e-12) {
    return makeError("camera: up vector must be finite and non-zero");
  }
  std::vector<Eigen::Vector3d> centers;
  map.forEachOccupied([&](const map::VoxelView& v) {
    const Eigen::Vector3d c = map.centerOf(v.key);
    if (view.visible(v, c)) centers.push_back(c);
  });
  if (centers.empty()) return makeError("camera: the map has no visible occupied voxel to frame");
  Eigen::Vector3d lo = centers.front();
  Eigen::Vector3d hi = lo;
  for (const auto& c : centers) {
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  Eigen::Vector3d target = 0.5 * (lo + hi);

  OrbitView o = orbit;
  o.distance_m = 1.0;
  const Camera oriented = orbitCamera(target, o, width_px, height_px, vertical_fov_deg, view.up_W);
  Eigen::Vector3d forward;
  Eigen::Vector3d right;
  Eigen::Vector3d down;
  basis(oriented.target_W - oriented.eye_W, oriented.up_W.normalized(), forward, right, down);
  const double tan_v = std::tan(0.5 * vertical_fov_deg * kDegToRad) * (1.0 - margin);
  const double tan_h = tan_v * static_cast<double>(width_px) / static_cast<double>(height_px);
  // Voxel corners stick out of the centers by at most h * sqrt(3) in any direction.
  const double h = 0.5 * std::sqrt(3.0) * map.resolution_m();
  // Eye = target - distance * forward. A point p with offset d = p - target has depth
  // dot(d, forward) + distance and lateral offsets independent of the distance, so the smallest
  // distance that keeps every point inside the (margin-reduced) frustum is a max over the points.
  // The target is then moved sideways so the projected extent is centered, and the distance
  // recomputed (a few rounds converge).
  double distance = 0.0;
  for (int round = 0; round < 4; ++round) {
    distance = 0.0;
    for (const auto& p : centers) {
      const Eigen::Vector3d d = p - target;
      const double need =
          std::max((std::abs(d.dot(right)) + h) / tan_h, (std::abs(d.dot(down)) + h) / tan_v) -
          d.dot(forward) + h;
      distance = std::max(distance, need);
    }
    distance = std::max(distance, 4.0 * map.resolution_m());
    if (round == 3) break;
    const Eigen::Vector3d eye = target - distance * forward;
    double min_x = std::numeric_limits<double>::infinity();
    double max_x = -min_x;
    double min_y = min_x;
    double max_y = -min_x;
    for (const auto& p : centers) {
      const Eigen::Vector3d d = p - eye;
      const double z = std::max(d.dot(forward), 1e-6);
      min_x = std::min(min_x, d.dot(right) / z);
      max_x = std::max(max_x, d.dot(right) / z);
      min_y = std::min(min_y, d.dot(down) / z);
      max_y = std::max(max_y, d.dot(down) / z);
    }
    // Shift along the image axes by the extent's center offset, at the target's depth.
    target += distance * (0.5 * (min_x + max_x) * right + 0.5 * (min_y + max_y) * down);
  }
  o.distance_m = orbit.distance_m > 0.0 ? orbit.distance_m : distance;
  const Eigen::Vector3d center = target;
  return orbitCamera(center, o, width_px, height_px, vertical_fov_deg, view.up_W);
}

}  // namespace sonomap::render
