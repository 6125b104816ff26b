#pragma once
// Network output -> per-pixel acoustic-category probabilities at the source image resolution.

#include <cstdint>
#include <vector>

#include "sonomap/core/category.hpp"
#include "sonomap/core/error.hpp"
#include "sonomap/core/image.hpp"
#include "sonomap/perception/label_mapping.hpp"
#include "sonomap/perception/segmenter.hpp"

namespace sonomap::perception {

/// Number of probability planes: the 8 categories, then "unknown" (plane 8).
inline constexpr int kNumCategoryPlanes = kNumCategories + 1;
inline constexpr int kUnknownPlane = kNumCategories;

struct CategoryOptions {
  /// For label outputs: probability given to the labelled class's category; the rest is spread
  /// evenly over the other 8 planes.
  float label_confidence = 0.8f;
  /// Overrides the manifest's softmax temperature when > 0.
  float softmax_temperature = 0.0f;
};

/// Per-pixel category probabilities and the resulting labels at image resolution.
struct CategorySegmentation {
  int width_px = 0;
  int height_px = 0;
  /// [plane][y][x], kNumCategoryPlanes planes, each pixel sums to 1.
  std::vector<float> probabilities;
  Image<std::uint8_t> labels;  ///< argmax category, 255 where "unknown" wins
  Image<float> confidence;     ///< probability of the chosen label (of "unknown" for 255)

  [[nodiscard]] float probability(int plane, int x, int y) const {
    return probabilities[(static_cast<std::size_t>(plane) * height_px + y) * width_px + x];
  }
};

/// Category probabilities at network resolution: for scores, softmax over the classes and the sum
/// of the class probabilities of each category; for labels, `label_confidence` on the class's
/// category. Errors: a class index outside the mapping.
[[nodiscard]] Expected<CategorySegmentation> categoriesAtNetworkResolution(
    const ClassOutput& output, const LabelMapping& mapping, float softmax_temperature,
    const CategoryOptions& options = {});

/// Maps the content rectangle of a network-resolution segmentation onto a width x height image:
/// probabilities bilinearly (pixel centers aligned), then labels = argmax, so boundaries fall
/// between network pixels instead of snapping to them. The content is in network input pixels;
/// with `stride` > 1 the segmentation holds every stride-th input pixel (ClassOutput::stride) and
/// is sampled where the network's own final upsampling would have: input x at output x / stride,
/// or at (x + 0.5) / stride - 0.5 with `half_pixel` (ClassOutput::half_pixel).
[[nodiscard]] CategorySegmentation resizeToImage(const CategorySegmentation& network,
                                                 int content_width_px, int content_height_px,
                                                 int width_px, int height_px, int stride = 1,
                                                 bool half_pixel = false);

/// Nearest-neighbour resize of a label map with pixel centers aligned (source pixel
/// floor((x + 0.5) * src_w / dst_w)), which never shifts a region: reads the top-left
/// `src_width_px` x `src_height_px` of `labels`.
template <typename T>
[[nodiscard]] Image<T> resizeLabelsNearest(const Image<T>& labels, int src_width_px,
                                           int src_height_px, int dst_width_px, int dst_height_px) {
  Image<T> out(dst_width_px, dst_height_px);
  std::vector<int> src_x(static_cast<std::size_t>(dst_width_px));
  for (int x = 0; x < dst_width_px; ++x) {
    src_x[static_cast<std::size_t>(x)] =
        static_cast<int>((static_cast<long long>(2 * x + 1) * src_width_px) / (2LL * dst_width_px));
  }
  for (int y = 0; y < dst_height_px; ++y) {
    const int sy = static_cast<int>((static_cast<long long>(2 * y + 1) * src_height_px) /
                                    (2LL * dst_height_px));
    for (int x = 0; x < dst_width_px; ++x)
      out(x, y) = labels(src_x[static_cast<std::size_t>(x)], sy);
  }
  return out;
}

/// Category probabilities and labels at width x height from a network output: class maps are
/// resized nearest-neighbour (center aligned) and then mapped; scores are mapped to category
/// probabilities at network resolution and those resized bilinearly (see resizeToImage).
[[nodiscard]] Expected<CategorySegmentation> categoriesFromOutput(
    const ClassOutput& output, const LabelMapping& mapping, float softmax_temperature, int width_px,
    int height_px, const CategoryOptions& options = {});

/// Runs `segmenter` on `image` and returns category probabilities and labels at the image's
/// resolution (the manifest's label set is mapped by `mapping`).
[[nodiscard]] Expected<CategorySegmentation> segmentCategories(Segmenter& segmenter,
                                                               const Image<Rgb8>& image,
                                                               const LabelMapping& mapping,
                                                               const CategoryOptions& options = {});

/// Recomputes labels and confidence from the probability planes (argmax; unknown -> 255).
void updateLabelsFromProbabilities(CategorySegmentation& segmentation);

}  // namespace sonomap::perception
