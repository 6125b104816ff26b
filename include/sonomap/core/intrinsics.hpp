#pragma once

#include <Eigen/Core>

#include "sonomap/core/error.hpp"

namespace sonomap {

/// Pinhole camera intrinsics (no distortion), in pixels. Pixel (u, v) has its center at
/// integer coordinates; u right, v down, z forward (optical frame).
struct PinholeIntrinsics {
  int width_px = 0;
  int height_px = 0;
  double fx_px = 0.0;
  double fy_px = 0.0;
  double cx_px = 0.0;
  double cy_px = 0.0;

  /// Back-projects pixel (u, v) at depth z_m into the sensor frame.
  [[nodiscard]] Eigen::Vector3f backProject(float u, float v, float z_m) const {
    return {static_cast<float>((u - cx_px) / fx_px * z_m),
            static_cast<float>((v - cy_px) / fy_px * z_m), z_m};
  }
  /// Projects a sensor-frame point (z > 0) to continuous pixel coordinates.
  [[nodiscard]] Eigen::Vector2d project(const Eigen::Vector3d& p_S) const {
    return {fx_px * p_S.x() / p_S.z() + cx_px, fy_px * p_S.y() / p_S.z() + cy_px};
  }
  /// Scales the intrinsics to an image of another size (e.g. a strided or resized image).
  [[nodiscard]] PinholeIntrinsics scaled(int new_width_px, int new_height_px) const;

  /// Checks that sizes are positive and focal lengths / principal point finite and positive.
  [[nodiscard]] Status validate(const std::string& what) const;
};

}  // namespace sonomap
