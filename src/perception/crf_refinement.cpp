#include "sonomap/perception/crf_refinement.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "sonomap/perception/projection.hpp"

namespace sonomap::perception {

Expected<CategorySegmentation> refineWithDenseCrf(const Image<Rgb8>& image,
                                                  const CategorySegmentation& segmentation,
                                                  const CrfRefinementOptions& options,
                                                  const Image<std::uint8_t>* pixel_state,
                                                  std::span<const float> positions_m) {
  const int w = segmentation.width_px;
  const int h = segmentation.height_px;
  if (image.width() != w || image.height() != h) {
    return makeError("dense CRF: image is {}x{} but the segmentation is {}x{}", image.width(),
                     image.height(), w, h);
  }
  if (pixel_state != nullptr && (pixel_state->width() != w || pixel_state->height() != h)) {
    return makeError("dense CRF: pixel state map is {}x{} but the segmentation is {}x{}",
                     pixel_state->width(), pixel_state->height(), w, h);
  }
  const std::size_t plane = static_cast<std::size_t>(w) * h;
  if (segmentation.probabilities.size() != plane * kNumCategoryPlanes) {
    return makeError("dense CRF: segmentation holds {} probabilities, expected {}",
                     segmentation.probabilities.size(), plane * kNumCategoryPlanes);
  }
  const bool fill = options.unknown == UnknownPolicy::kFill;
  const int num_labels = fill ? kNumCategories : kNumCategoryPlanes;
  const float floor_p = std::clamp(options.min_probability, 1e-30f, 0.5f);
  const auto empty = static_cast<std::uint8_t>(PixelState::kEmpty);

  std::vector<float> unary(plane * static_cast<std::size_t>(num_labels));
  const float uniform = -std::log(1.0f / static_cast<float>(num_labels));
  for (std::size_t i = 0; i < plane; ++i) {
    if (pixel_state != nullptr && (*pixel_state)[i] == empty) {
      for (int k = 0; k < num_labels; ++k) unary[k * plane + i] = uniform;
      continue;
    }
    const float unknown_share =
        fill ? segmentation.probabilities[kUnknownPlane * plane + i] / kNumCategories : 0.0f;
    for (int k = 0; k < num_labels; ++k) {
      const float p = segmentation.probabilities[k * plane + i] + unknown_share;
      unary[k * plane + i] = -std::log(std::max(p, floor_p));
    }
  }
  auto crf = runDenseCrf(image, unary, num_labels, options.crf, positions_m);
  if (!crf) return crf.error();

  CategorySegmentation out;
  out.width_px = w;
  out.height_px = h;
  out.probabilities.assign(plane * kNumCategoryPlanes, 0.0f);
  std::copy(crf->probabilities.begin(), crf->probabilities.end(), out.probabilities.begin());
  updateLabelsFromProbabilities(out);
  return out;
}

}  // namespace sonomap::perception
