#include "sonomap/perception/geometric_prior.hpp"

#include <cmath>

#include <Eigen/Geometry>

namespace sonomap::perception {

Image<Eigen::Vector3f> depthNormals(const Image<float>& depth_m,
                                    const PinholeIntrinsics& intrinsics,
                                    const GeometricPriorOptions& options) {
  const int w = depth_m.width();
  const int h = depth_m.height();
  const PinholeIntrinsics K = (intrinsics.width_px == w && intrinsics.height_px == h)
                                  ? intrinsics
                                  : intrinsics.scaled(w, h);
  Image<Eigen::Vector3f> normals(w, h, Eigen::Vector3f::Zero());
  const int s = std::max(options.normal_step_px, 1);
  const auto valid = [](float z) { return z > 0.0f && std::isfinite(z); };
  for (int y = s; y < h - s; ++y) {
    for (int x = s; x < w - s; ++x) {
      const float z = depth_m(x, y);
      const float zl = depth_m(x - s, y), zr = depth_m(x + s, y);
      const float zu = depth_m(x, y - s), zd = depth_m(x, y + s);
      if (!valid(z) || !valid(zl) || !valid(zr) || !valid(zu) || !valid(zd)) continue;
      const float step = options.max_relative_depth_step * z;
      if (std::abs(zl - z) > step || std::abs(zr - z) > step || std::abs(zu - z) > step ||
          std::abs(zd - z) > step) {
        continue;
      }
      const Eigen::Vector3f dx =
          K.backProject(static_cast<float>(x + s), static_cast<float>(y), zr) -
          K.backProject(static_cast<float>(x - s), static_cast<float>(y), zl);
      const Eigen::Vector3f dy =
          K.backProject(static_cast<float>(x), static_cast<float>(y + s), zd) -
          K.backProject(static_cast<float>(x), static_cast<float>(y - s), zu);
      Eigen::Vector3f n = dx.cross(dy);
      const float norm = n.norm();
      if (!(norm > 0.0f)) continue;
      n /= norm;
      const Eigen::Vector3f p = K.backProject(static_cast<float>(x), static_cast<float>(y), z);
      if (n.dot(p) > 0.0f) n = -n;  // facing the camera
      normals(x, y) = n;
    }
  }
  return normals;
}

int applyGeometricPrior(CategorySegmentation& seg, const Image<float>& depth_m,
                        const PinholeIntrinsics& intrinsics, const Eigen::Vector3f& up_S,
                        const GeometricPriorOptions& options) {
  if (depth_m.width() != seg.width_px || depth_m.height() != seg.height_px) return 0;
  const Image<Eigen::Vector3f> normals = depthNormals(depth_m, intrinsics, options);
  const std::size_t plane = static_cast<std::size_t>(seg.width_px) * seg.height_px;
  const Image<std::uint8_t> before = seg.labels;
  const auto wall = static_cast<int>(Category::kWall);
  const auto floor = static_cast<int>(Category::kFloor);
  const auto ceiling = static_cast<int>(Category::kCeiling);
  const auto window = static_cast<int>(Category::kWindow);
  const auto door = static_cast<int>(Category::kDoor);
  for (std::size_t i = 0; i < plane; ++i) {
    const Eigen::Vector3f& n = normals[i];
    if (n.isZero()) continue;
    const float c = n.dot(up_S);
    const auto scale = [&](int category) {
      seg.probabilities[static_cast<std::size_t>(category) * plane + i] *= options.penalty;
    };
    if (std::abs(c) < options.vertical_max_cos) {
      scale(floor);
      scale(ceiling);
    } else if (std::abs(c) > options.horizontal_min_cos) {
      scale(wall);
      scale(window);
      scale(door);
      scale(c > 0.0f ? ceiling : floor);  // facing up: not a ceiling; facing down: not a floor
    } else {
      continue;
    }
    float sum = 0.0f;
    for (int k = 0; k < kNumCategoryPlanes; ++k) {
      sum += seg.probabilities[static_cast<std::size_t>(k) * plane + i];
    }
    if (sum > 0.0f) {
      for (int k = 0; k < kNumCategoryPlanes; ++k) {
        seg.probabilities[static_cast<std::size_t>(k) * plane + i] /= sum;
      }
    }
  }
  updateLabelsFromProbabilities(seg);
  int changed = 0;
  for (std::size_t i = 0; i < plane; ++i) changed += seg.labels[i] != before[i] ? 1 : 0;
  return changed;
}

}  // namespace sonomap::perception
