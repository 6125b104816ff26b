#pragma once
// The whole perception chain for one frame: project the cloud (eq. 1), fill holes, segment with
// the CNN, map classes to categories, refine with the dense CRF, carry labels back to the points.

#include <optional>
#include <vector>

#include "sonomap/core/error.hpp"
#include "sonomap/core/intrinsics.hpp"
#include "sonomap/core/point_cloud.hpp"
#include "sonomap/perception/category_segmentation.hpp"
#include "sonomap/perception/crf_refinement.hpp"
#include "sonomap/perception/geometric_prior.hpp"
#include "sonomap/perception/hole_filling.hpp"
#include "sonomap/perception/label_mapping.hpp"
#include "sonomap/perception/point_labels.hpp"
#include "sonomap/perception/projection.hpp"
#include "sonomap/perception/segmenter.hpp"

namespace sonomap::perception {

struct CloudSegmentationOptions {
  ProjectionOptions projection;
  HoleFillOptions hole_fill;
  CategoryOptions categories;
  /// Geometric prior from the depth (geometric_prior.hpp), before the CRF.
  bool use_geometric_prior = false;
  GeometricPriorOptions geometric_prior;
  /// The scene's up in the sensor frame: the camera's up for a level camera.
  Eigen::Vector3f up_S = -Eigen::Vector3f::UnitY();
  bool use_crf = true;
  /// Keep the CNN's segmentation before the CRF in the result (for figures); costs a copy.
  bool keep_before_crf = false;
  CrfRefinementOptions crf;
  PointLabelOptions points;
};

/// Wall-clock time of each stage, milliseconds.
struct PerceptionTimes {
  double projection_ms = 0.0;
  double hole_filling_ms = 0.0;
  double cnn_ms = 0.0;  ///< network and category mapping (and the geometric prior)
  double crf_ms = 0.0;
  double labeling_ms = 0.0;
};

struct CloudSegmentation {
  ProjectedImage image;                            ///< after hole filling
  CategorySegmentation segmentation;               ///< final (after the CRF when enabled)
  std::optional<CategorySegmentation> before_crf;  ///< the CNN's, when keep_before_crf
  std::vector<float> point_confidence;             ///< one per point, beside cloud_S.categories
  int filled_pixels = 0;
  PerceptionTimes times;
};

/// Runs the chain on `cloud_S` and fills cloud_S.categories. Errors from any stage.
[[nodiscard]] Expected<CloudSegmentation> segmentCloud(
    PointCloud& cloud_S, const PinholeIntrinsics& intrinsics, Segmenter& segmenter,
    const LabelMapping& mapping, const CloudSegmentationOptions& options = {});

}  // namespace sonomap::perception
