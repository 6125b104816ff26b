#pragma once
// Whole figures: a map view with its material legend and caption (paper Fig. 5 c-d), and the
// per-frame panels of the perception chain (paper Fig. 4 and Fig. 5 a-b).

#include <string>

#include "sonomap/core/error.hpp"
#include "sonomap/core/image.hpp"
#include "sonomap/perception/category_segmentation.hpp"
#include "sonomap/perception/projection.hpp"
#include "sonomap/render/annotate.hpp"
#include "sonomap/render/camera.hpp"
#include "sonomap/render/map_view.hpp"

namespace sonomap::map {
class VoxelMap;
}

namespace sonomap::render {

struct MapFigureOptions {
  MapViewOptions view;
  bool legend = true;       ///< material legend (material mode), in the corner hiding the least map
  bool percentages = true;  ///< voxel share per category in the legend
  /// Caption under the image; empty: "<Color|Material> map, <res> cm voxels, N voxels shown" plus
  /// what was hidden and how many voxels ("; ceiling hidden (M voxels, cut away to see inside)").
  std::string caption;
  bool show_caption = true;
};

/// renderMapView plus the legend and caption.
[[nodiscard]] Expected<Image<Rgb8>> renderMapFigure(const map::VoxelMap& map, const Camera& camera,
                                                    const MapFigureOptions& options = {});

struct FramePanelOptions {
  std::string title;  ///< line above the panels, e.g. "frame 50"; empty: none
  /// Panel labels (reconstructed image, before the CRF, after the CRF).
  std::string image_label = "(a) projected image after hole filling";
  std::string before_label = "(b) CNN segmentation";
  std::string after_label = "(c) after the dense CRF";
  bool percentages = true;  ///< pixel share per category in the legend (of the final panel)
  double text_scale = 0.6;
};

/// One image: the reconstructed (projected, hole-filled) image, the segmentation before the CRF
/// (when `before_crf` is given) and after it, side by side and labelled, and a legend of the
/// categories present in either segmentation. Unknown pixels are black; segmentations of another
/// size than the image are resized nearest-neighbour. Errors: empty image or segmentation.
[[nodiscard]] Expected<Image<Rgb8>> renderFramePanels(
    const perception::ProjectedImage& image, const perception::CategorySegmentation* before_crf,
    const perception::CategorySegmentation& after_crf, const FramePanelOptions& options = {});

}  // namespace sonomap::render
