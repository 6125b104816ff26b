#pragma once
// Labels for an organized RGB-D frame from the sensor's own registered color image: the CNN sees
// the camera image (no holes, no black blocks), the CRF runs at the segmentation size, and each
// point takes the label of its pixel through the cloud's pixel index, so no point loses its label
// to a hole of the rebuilt image. The paper's cloud-to-image projection (cloud_segmentation.hpp)
// stays the path for unorganized clouds.

#include "sonomap/core/error.hpp"
#include "sonomap/core/image.hpp"
#include "sonomap/core/intrinsics.hpp"
#include "sonomap/core/point_cloud.hpp"
#include "sonomap/perception/cloud_segmentation.hpp"

namespace sonomap::perception {

/// Segments `color` (registered to `depth_m`, same size as `intrinsics`) and labels `cloud_S`,
/// whose pixel_index holds each point's pixel in `color`. The CNN gets the full color image
/// (the segmenter resizes it to its input); category probabilities, the CRF (when enabled) and
/// the result are at options.projection's size (0: the color image's). `depth_m` (may be empty)
/// gives the CRF's 3-D position kernel its points. The result's `image` holds the color image at
/// that size with every pixel marked kProjected. Errors: sizes that do not match, a cloud
/// without pixel index, network or CRF errors.
[[nodiscard]] Expected<CloudSegmentation> segmentColorImage(
    PointCloud& cloud_S, const Image<Rgb8>& color, const Image<float>& depth_m,
    const PinholeIntrinsics& intrinsics, Segmenter& segmenter, const LabelMapping& mapping,
    const CloudSegmentationOptions& options = {});

/// segmentColorImage in two stages, so that the network of the next frame can run while this
/// one's CRF does (pipeline/mapping_session.hpp). The first stage: the checks, the resized
/// images, the network, the categories and the geometric prior; the second: the CRF and the
/// point labels. Running both gives exactly segmentColorImage's result.
struct ColorSegmentationStage {
  CloudSegmentation result;  ///< image and network categories (no CRF, no point labels yet)
  int color_width_px = 0;    ///< the camera image the cloud's pixel index refers to
  int color_height_px = 0;
  bool has_depth = false;  ///< the frame had a depth image (the CRF's position kernel)
};
[[nodiscard]] Expected<ColorSegmentationStage> segmentColorImageNetwork(
    const PointCloud& cloud_S, const Image<Rgb8>& color, const Image<float>& depth_m,
    const PinholeIntrinsics& intrinsics, Segmenter& segmenter, const LabelMapping& mapping,
    const CloudSegmentationOptions& options = {});
/// The second stage on `cloud` (the first stage's cloud or a copy with the same points and pixel
/// index, e.g. in the world frame): fills cloud.categories and the result's point_confidence.
[[nodiscard]] Expected<CloudSegmentation> finishColorSegmentation(
    ColorSegmentationStage stage, PointCloud& cloud, const CloudSegmentationOptions& options = {});

/// Back-projects a depth image (0 or non-finite = no point) through `intrinsics` scaled to the
/// depth image's size: 3 floats per pixel, sensor frame, NaN where there is no point. For the
/// CRF's position kernel.
[[nodiscard]] std::vector<float> pixelPositions(const Image<float>& depth_m,
                                                const PinholeIntrinsics& intrinsics);

}  // namespace sonomap::perception
