#include "sonomap/perception/rgbd_segmentation.hpp"

#include <chrono>
#include <cmath>
#include <limits>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace sonomap::perception {

namespace {
using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

Image<Rgb8> resizeColor(const Image<Rgb8>& color, int width, int height) {
  if (color.width() == width && color.height() == height) return color;
  Image<Rgb8> out(width, height);
  const cv::Mat src(color.height(), color.width(), CV_8UC3, const_cast<Rgb8*>(color.data()));
  cv::Mat dst(height, width, CV_8UC3, out.data());
  // Area averaging when shrinking: every camera pixel contributes, no aliasing.
  cv::resize(src, dst, dst.size(), 0, 0, cv::INTER_AREA);
  return out;
}

/// Nearest depth sample per pixel of the smaller image (depth must never be averaged across an
/// edge: that invents points between the foreground and the background).
Image<float> resizeDepthNearest(const Image<float>& depth, int width, int height) {
  if (depth.width() == width && depth.height() == height) return depth;
  return resizeLabelsNearest(depth, depth.width(), depth.height(), width, height);
}
}  // namespace

std::vector<float> pixelPositions(const Image<float>& depth_m,
                                  const PinholeIntrinsics& intrinsics) {
  const int w = depth_m.width();
  const int h = depth_m.height();
  const PinholeIntrinsics K = (intrinsics.width_px == w && intrinsics.height_px == h)
                                  ? intrinsics
                                  : intrinsics.scaled(w, h);
  std::vector<float> out(static_cast<std::size_t>(w) * h * 3,
                         std::numeric_limits<float>::quiet_NaN());
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const float z = depth_m(x, y);
      if (!(z > 0.0f) || !std::isfinite(z)) continue;
      const Eigen::Vector3f p = K.backProject(static_cast<float>(x), static_cast<float>(y), z);
      float* o = out.data() + (static_cast<std::size_t>(y) * w + x) * 3;
      o[0] = p.x();
      o[1] = p.y();
      o[2] = p.z();
    }
  }
  return out;
}

Expected<ColorSegmentationStage> segmentColorImageNetwork(
    const PointCloud& cloud_S, const Image<Rgb8>& color, const Image<float>& depth_m,
    const PinholeIntrinsics& intrinsics, Segmenter& segmenter, const LabelMapping& mapping,
    const CloudSegmentationOptions& options) {
  if (color.empty()) return makeError("color labels: the frame has no color image");
  if (color.width() != intrinsics.width_px || color.height() != intrinsics.height_px) {
    return makeError("color labels: color image is {}x{} but the intrinsics are for {}x{}",
                     color.width(), color.height(), intrinsics.width_px, intrinsics.height_px);
  }
  if (!depth_m.empty() &&
      (depth_m.width() != color.width() || depth_m.height() != color.height())) {
    return makeError("color labels: depth image is {}x{} but the color image is {}x{}",
                     depth_m.width(), depth_m.height(), color.width(), color.height());
  }
  if (cloud_S.pixel_index.size() != cloud_S.points.size()) {
    return makeError(
        "color labels: the cloud has no pixel index (use the projection path for "
        "unorganized clouds)");
  }
  const int w = options.projection.width_px > 0 ? options.projection.width_px : color.width();
  const int h = options.projection.height_px > 0 ? options.projection.height_px : color.height();

  ColorSegmentationStage stage;
  stage.color_width_px = color.width();
  stage.color_height_px = color.height();
  stage.has_depth = !depth_m.empty();
  CloudSegmentation& out = stage.result;
  auto start = Clock::now();
  out.image.color = resizeColor(color, w, h);
  out.image.state = Image<std::uint8_t>(w, h, static_cast<std::uint8_t>(PixelState::kProjected));
  out.image.depth_m =
      depth_m.empty() ? Image<float>(w, h, 0.0f) : resizeDepthNearest(depth_m, w, h);
  out.image.intrinsics = intrinsics.scaled(w, h);
  out.times.projection_ms = msSince(start);

  start = Clock::now();
  auto output = segmenter.segment(color);
  if (!output) return output.error();
  auto categories = categoriesFromOutput(*output, mapping, segmenter.manifest().softmax_temperature,
                                         w, h, options.categories);
  if (!categories) return categories.error();
  out.segmentation = std::move(categories).value();
  if (options.use_geometric_prior && !depth_m.empty()) {
    applyGeometricPrior(out.segmentation, out.image.depth_m, out.image.intrinsics, options.up_S,
                        options.geometric_prior);
  }
  out.times.cnn_ms = msSince(start);
  return stage;
}

Expected<CloudSegmentation> finishColorSegmentation(ColorSegmentationStage stage,
                                                    PointCloud& cloud_S,
                                                    const CloudSegmentationOptions& options) {
  CloudSegmentation out = std::move(stage.result);
  const int w = out.segmentation.width_px;
  const int src_w = stage.color_width_px;
  const int src_h = stage.color_height_px;
  if (cloud_S.pixel_index.size() != cloud_S.points.size()) {
    return makeError("color labels: the cloud has no pixel index");
  }
  if (options.keep_before_crf && options.use_crf) out.before_crf = out.segmentation;
  auto start = Clock::now();
  if (options.use_crf) {
    std::vector<float> positions;
    if (options.crf.crf.position_weight > 0.0f && stage.has_depth) {
      positions = pixelPositions(out.image.depth_m, out.image.intrinsics);
    }
    auto refined =
        refineWithDenseCrf(out.image.color, out.segmentation, options.crf, nullptr, positions);
    if (!refined) return refined.error();
    out.segmentation = std::move(refined).value();
    out.times.crf_ms = msSince(start);
  }

  start = Clock::now();
  const std::size_t src_pixels = static_cast<std::size_t>(src_w) * src_h;
  // Pixel (u, v) of the camera image lies in pixel floor((u + 0.5) w / W) of the segmentation.
  std::vector<int> column(static_cast<std::size_t>(src_w));
  for (int u = 0; u < src_w; ++u) {
    column[static_cast<std::size_t>(u)] =
        static_cast<int>((static_cast<long long>(2 * u + 1) * w) / (2LL * src_w));
  }
  const int h = out.segmentation.height_px;
  std::vector<int> row(static_cast<std::size_t>(src_h));
  for (int v = 0; v < src_h; ++v) {
    row[static_cast<std::size_t>(v)] =
        static_cast<int>((static_cast<long long>(2 * v + 1) * h) / (2LL * src_h));
  }
  cloud_S.categories.assign(cloud_S.size(), kUnknownLabel);
  out.point_confidence.assign(cloud_S.size(), 0.0f);
  const float min_confidence = options.points.min_confidence;
  for (std::size_t i = 0; i < cloud_S.size(); ++i) {
    const std::uint32_t pixel = cloud_S.pixel_index[i];
    if (pixel >= src_pixels) continue;
    const int u = static_cast<int>(pixel % static_cast<std::uint32_t>(src_w));
    const int v = static_cast<int>(pixel / static_cast<std::uint32_t>(src_w));
    const std::size_t p = static_cast<std::size_t>(row[static_cast<std::size_t>(v)]) * w +
                          column[static_cast<std::size_t>(u)];
    const float c = out.segmentation.confidence[p];
    if (c < min_confidence) continue;
    const std::uint8_t label = out.segmentation.labels[p];
    cloud_S.categories[i] = label;
    out.point_confidence[i] = label == kUnknownLabel ? 0.0f : c;
  }
  out.times.labeling_ms = msSince(start);
  return out;
}

Expected<CloudSegmentation> segmentColorImage(PointCloud& cloud_S, const Image<Rgb8>& color,
                                              const Image<float>& depth_m,
                                              const PinholeIntrinsics& intrinsics,
                                              Segmenter& segmenter, const LabelMapping& mapping,
                                              const CloudSegmentationOptions& options) {
  auto stage =
      segmentColorImageNetwork(cloud_S, color, depth_m, intrinsics, segmenter, mapping, options);
  if (!stage) return stage.error();
  return finishColorSegmentation(std::move(stage).value(), cloud_S, options);
}

}  // namespace sonomap::perception
