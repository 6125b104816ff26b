#include "sonomap/perception/cloud_segmentation.hpp"

#include <chrono>

#include "sonomap/perception/rgbd_segmentation.hpp"

namespace sonomap::perception {

namespace {
using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}
}  // namespace

Expected<CloudSegmentation> segmentCloud(PointCloud& cloud_S, const PinholeIntrinsics& intrinsics,
                                         Segmenter& segmenter, const LabelMapping& mapping,
                                         const CloudSegmentationOptions& options) {
  CloudSegmentation out;
  auto start = Clock::now();
  auto projected = projectCloud(cloud_S, intrinsics, options.projection);
  if (!projected) return projected.error();
  out.image = std::move(projected).value();
  out.times.projection_ms = msSince(start);

  start = Clock::now();
  out.filled_pixels = fillHoles(out.image, options.hole_fill);
  out.times.hole_filling_ms = msSince(start);

  start = Clock::now();
  auto categories = segmentCategories(segmenter, out.image.color, mapping, options.categories);
  if (!categories) return categories.error();
  out.segmentation = std::move(categories).value();
  if (options.use_geometric_prior) {
    applyGeometricPrior(out.segmentation, out.image.depth_m, out.image.intrinsics, options.up_S,
                        options.geometric_prior);
  }
  out.times.cnn_ms = msSince(start);

  if (options.keep_before_crf && options.use_crf) out.before_crf = out.segmentation;
  if (options.use_crf) {
    start = Clock::now();
    // The position kernel sees only pixels with a real point (filled pixels have none).
    std::vector<float> positions;
    if (options.crf.crf.position_weight > 0.0f) {
      positions = pixelPositions(out.image.depth_m, out.image.intrinsics);
    }
    auto refined = refineWithDenseCrf(out.image.color, out.segmentation, options.crf,
                                      &out.image.state, positions);
    if (!refined) return refined.error();
    out.segmentation = std::move(refined).value();
    out.times.crf_ms = msSince(start);
  }

  start = Clock::now();
  out.point_confidence = labelPoints(cloud_S, out.image, out.segmentation, options.points);
  out.times.labeling_ms = msSince(start);
  return out;
}

}  // namespace sonomap::perception
