#pragma once
// A pinhole look-at camera for software renders of maps: eye, target, up, vertical field of view
// and image size; orbit parameters around a target; a default view that frames a whole map.

#include <optional>

#include <Eigen/Core>

#include "sonomap/core/error.hpp"

namespace sonomap::map {
class VoxelMap;
}

namespace sonomap::render {

struct MapViewOptions;

/// Look-at pinhole camera. Image x grows to the right, y downwards; pixel centers at i + 0.5.
struct Camera {
  Eigen::Vector3d eye_W = Eigen::Vector3d(0.0, -5.0, 3.0);
  Eigen::Vector3d target_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d up_W = Eigen::Vector3d::UnitZ();  ///< need not be orthogonal to the view axis
  double vertical_fov_deg = 45.0;
  int width_px = 1280;
  int height_px = 960;

  /// Finite vectors, eye != target, up not parallel to the view axis, fov in (0, 170) degrees,
  /// 1..16384 pixels per side. The message names the offending parameter.
  [[nodiscard]] Status validate() const;
};

/// World -> camera frame of a valid camera (x right, y down, z forward, like the sensor frame),
/// and the focal length in pixels.
struct CameraFrame {
  Eigen::Matrix3d R_C_W;  ///< rows: right, down, forward
  Eigen::Vector3d eye_W;
  double focal_px = 0.0;
  double cx_px = 0.0;
  double cy_px = 0.0;

  /// Camera-frame coordinates of a world point.
  [[nodiscard]] Eigen::Vector3d toCamera(const Eigen::Vector3d& p_W) const {
    return R_C_W * (p_W - eye_W);
  }
  /// Pixel coordinates (continuous; pixel (i, j) covers [i, i+1) x [j, j+1)) of a world point,
  /// nullopt behind the camera (z <= 1e-9).
  [[nodiscard]] std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& p_W) const;
};

/// The camera frame of `camera`; errors as Camera::validate.
[[nodiscard]] Expected<CameraFrame> cameraFrame(const Camera& camera);

/// Orbit parameters around a target: azimuth counter-clockwise about `up` from the +x axis (for
/// up = +z), elevation above the horizontal plane, distance from the target.
struct OrbitView {
  double azimuth_deg = -60.0;
  double elevation_deg = 55.0;
  double distance_m = 0.0;  ///< <= 0: choose the distance that frames the map (defaultMapCamera)
};

/// Camera at `view` around `target_W` (distance_m must be > 0). `up_W` defines the horizontal
/// plane; for up = +z, azimuth 0 looks from +x towards the target.
[[nodiscard]] Camera orbitCamera(const Eigen::Vector3d& target_W, const OrbitView& view,
                                 int width_px, int height_px, double vertical_fov_deg = 45.0,
                                 const Eigen::Vector3d& up_W = Eigen::Vector3d::UnitZ());

/// A camera at `azimuth_deg` / `elevation_deg` (OrbitView) around the voxels `view` would draw
/// (hidden ones excluded; up = view.up_W), at the smallest distance that keeps every drawn voxel
/// inside the image with `margin` (fraction of the image half-size left free on each side), the
/// target shifted so the map is centered in the image. An orbit distance > 0 is used as given.
/// The 5-argument form uses the default MapViewOptions (ceiling hidden) with up from
/// estimateUpAxis(map) (the labelled floor's normal), +z when the map has no floor/ceiling labels.
/// Errors: no visible voxel, bad image size, angles, fov or margin.
[[nodiscard]] Expected<Camera> defaultMapCamera(const map::VoxelMap& map, int width_px,
                                                int height_px, double azimuth_deg = -60.0,
                                                double elevation_deg = 55.0);
[[nodiscard]] Expected<Camera> defaultMapCamera(const map::VoxelMap& map, int width_px,
                                                int height_px, const OrbitView& orbit,
                                                const MapViewOptions& view,
                                                double vertical_fov_deg = 45.0,
                                                double margin = 0.06);

}  // namespace sonomap::render
