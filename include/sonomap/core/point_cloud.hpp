#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "sonomap/core/image.hpp"

namespace sonomap {

/// A point cloud with optional per-point attributes. The frame of `points` is carried by the
/// variable's name (`cloud_S`, `cloud_W`). Every non-empty attribute has points.size() entries.
struct PointCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<Rgb8> colors;                ///< empty, or one color per point
  std::vector<std::uint8_t> categories;    ///< empty, or one Category id (255 unknown) per point
  std::vector<std::uint32_t> pixel_index;  ///< empty, or linear index y*width+x of the source pixel
  /// Empty (every label counts once), or the weight (1..255) each point's label adds to its
  /// voxel's material histogram: confidence-weighted fusion.
  std::vector<std::uint8_t> label_weights;

  [[nodiscard]] std::size_t size() const { return points.size(); }
  [[nodiscard]] bool empty() const { return points.empty(); }
  void reserve(std::size_t n) {
    points.reserve(n);
    colors.reserve(n);
  }
};

}  // namespace sonomap
