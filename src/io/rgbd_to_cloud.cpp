#include "sonomap/io/rgbd_to_cloud.hpp"

#include <cmath>
#include <cstdint>

namespace sonomap::io {
namespace {

Expected<PointCloud> filterCloud(const Frame& frame, const CloudOptions& options,
                                 CloudStats& stats) {
  const PointCloud& in = frame.cloud_S;
  const std::size_t n = in.size();
  const bool has_colors = in.colors.size() == n;
  const bool has_categories = in.categories.size() == n;
  const bool has_pixels = in.pixel_index.size() == n;
  if ((!in.colors.empty() && !has_colors) || (!in.categories.empty() && !has_categories) ||
      (!in.pixel_index.empty() && !has_pixels)) {
    return makeError(
        "{}: cloud attributes do not match its {} points (colors {}, categories {}, pixel_index "
        "{})",
        frame.source, n, in.colors.size(), in.categories.size(), in.pixel_index.size());
  }
  PointCloud out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = in.points[i];
    if (!p.allFinite()) {
      ++stats.invalid_depth;
      continue;
    }
    if (p.z() < options.min_depth_m || p.z() > options.max_depth_m) {
      ++stats.out_of_range;
      continue;
    }
    ++stats.valid;
    out.points.push_back(p);
    if (has_colors) out.colors.push_back(in.colors[i]);
    if (has_categories) out.categories.push_back(in.categories[i]);
    if (has_pixels) out.pixel_index.push_back(in.pixel_index[i]);
  }
  return out;
}

}  // namespace

Expected<PointCloud> depthToCloud(const Frame& frame, const CloudOptions& options,
                                  CloudStats* stats) {
  CloudStats local;
  CloudStats& counts = stats != nullptr ? *stats : local;
  counts = {};
  if (options.stride_px < 1) {
    return makeError("depthToCloud: stride_px must be >= 1, got {}", options.stride_px);
  }
  if (!(options.min_depth_m >= 0.0) || !(options.max_depth_m > options.min_depth_m)) {
    return makeError("depthToCloud: need 0 <= min_depth_m < max_depth_m, got [{}, {}]",
                     options.min_depth_m, options.max_depth_m);
  }
  if (!frame.cloud_S.empty()) {
    return filterCloud(frame, options, counts);
  }
  if (frame.depth_m.empty()) {
    return makeError("{}: frame has neither a depth image nor a point cloud", frame.source);
  }
  const int width = frame.depth_m.width();
  const int height = frame.depth_m.height();
  const bool has_color = !frame.color.empty();
  const bool has_categories = !frame.categories.empty();
  if (has_color && (frame.color.width() != width || frame.color.height() != height)) {
    return makeError("{}: color image is {}x{} but depth is {}x{} (they must be registered)",
                     frame.source, frame.color.width(), frame.color.height(), width, height);
  }
  if (has_categories &&
      (frame.categories.width() != width || frame.categories.height() != height)) {
    return makeError("{}: category image is {}x{} but depth is {}x{}", frame.source,
                     frame.categories.width(), frame.categories.height(), width, height);
  }
  const PinholeIntrinsics& K = frame.intrinsics;
  if (Status valid = K.validate(frame.source + ": intrinsics"); !valid) {
    return valid.error();
  }
  if (K.width_px != width || K.height_px != height) {
    return makeError("{}: intrinsics are for {}x{} images but depth is {}x{}", frame.source,
                     K.width_px, K.height_px, width, height);
  }

  const int stride = options.stride_px;
  const std::size_t visited = static_cast<std::size_t>((width + stride - 1) / stride) *
                              static_cast<std::size_t>((height + stride - 1) / stride);
  PointCloud cloud;
  cloud.points.reserve(visited);
  if (has_color) cloud.colors.reserve(visited);
  if (has_categories) cloud.categories.reserve(visited);
  cloud.pixel_index.reserve(visited);
  const float min_z = static_cast<float>(options.min_depth_m);
  const float max_z = static_cast<float>(options.max_depth_m);
  for (int v = 0; v < height; v += stride) {
    for (int u = 0; u < width; u += stride) {
      const float z = frame.depth_m(u, v);
      if (!std::isfinite(z) || z == 0.0f) {
        ++counts.invalid_depth;
        continue;
      }
      if (z < min_z || z > max_z) {
        ++counts.out_of_range;
        continue;
      }
      ++counts.valid;
      cloud.points.push_back(K.backProject(static_cast<float>(u), static_cast<float>(v), z));
      const std::size_t linear = static_cast<std::size_t>(v) * width + u;
      cloud.pixel_index.push_back(static_cast<std::uint32_t>(linear));
      if (has_color) cloud.colors.push_back(frame.color[linear]);
      if (has_categories) cloud.categories.push_back(frame.categories[linear]);
    }
  }
  return cloud;
}

PointCloud transformCloud(const PointCloud& cloud_S, const Transform& T_W_S) {
  PointCloud cloud_W;
  cloud_W.colors = cloud_S.colors;
  cloud_W.categories = cloud_S.categories;
  cloud_W.label_weights = cloud_S.label_weights;
  cloud_W.pixel_index = cloud_S.pixel_index;
  cloud_W.points.resize(cloud_S.points.size());
  const Eigen::Matrix3d R = T_W_S.linear();
  const Eigen::Vector3d t = T_W_S.translation();
  for (std::size_t i = 0; i < cloud_S.points.size(); ++i) {
    cloud_W.points[i] = (R * cloud_S.points[i].cast<double>() + t).cast<float>();
  }
  return cloud_W;
}

}  // namespace sonomap::io
