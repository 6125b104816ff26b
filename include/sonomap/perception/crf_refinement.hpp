#pragma once
// Glue between the category probabilities and the dense CRF: builds the unary, runs runDenseCrf,
// and returns the refined segmentation.

#include <cstdint>
#include <span>

#include "sonomap/core/error.hpp"
#include "sonomap/core/image.hpp"
#include "sonomap/perception/category_segmentation.hpp"
#include "sonomap/perception/dense_crf.hpp"

namespace sonomap::perception {

/// What the CRF does with the probability of "unknown" (classes outside the 8 categories).
enum class UnknownPolicy {
  /// Paper Fig. 4c: an 8-label CRF; each pixel's unknown mass is spread evenly over the 8
  /// categories, so a pixel the network calls "other" has a (near) uniform unary and takes its
  /// label from similar neighbours. Every pixel ends with a category.
  kFill,
  /// A 9-label CRF with "unknown" as a label of its own; it smooths unknown regions but keeps them.
  kKeep,
};

struct CrfRefinementOptions {
  DenseCrfOptions crf;  ///< iterations, kernels, RGB or LAB pairwise
  UnknownPolicy unknown = UnknownPolicy::kFill;
  /// Probabilities are clamped to this before -log, so a zero does not become an infinite unary.
  float min_probability = 1e-5f;
};

/// Refines `segmentation` (at the resolution of `image`) with the dense CRF. Pixels whose
/// `pixel_state` (optional, PixelState values) is kEmpty get a uniform unary: no point and no
/// color there, so only their neighbours decide. `positions_m` (optional, 3 per pixel, NaN
/// without a point) feeds the position kernel (options.crf.position_weight). Errors: size
/// mismatch, CRF errors.
[[nodiscard]] Expected<CategorySegmentation> refineWithDenseCrf(
    const Image<Rgb8>& image, const CategorySegmentation& segmentation,
    const CrfRefinementOptions& options = {}, const Image<std::uint8_t>* pixel_state = nullptr,
    std::span<const float> positions_m = {});

}  // namespace sonomap::perception
