#include "sonomap/perception/category_segmentation.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace sonomap::perception {

namespace {

int planeOf(std::uint8_t category) { return category < kNumCategories ? category : kUnknownPlane; }

CategorySegmentation emptySegmentation(int width, int height) {
  CategorySegmentation s;
  s.width_px = width;
  s.height_px = height;
  s.probabilities.assign(static_cast<std::size_t>(kNumCategoryPlanes) * width * height, 0.0f);
  return s;
}

Expected<CategorySegmentation> fromLabels(const Image<std::uint16_t>& labels,
                                          const LabelMapping& mapping, float confidence) {
  const float on = std::clamp(confidence, 1.0f / kNumCategoryPlanes, 1.0f);
  const float off = (1.0f - on) / (kNumCategoryPlanes - 1);
  CategorySegmentation s = emptySegmentation(labels.width(), labels.height());
  std::fill(s.probabilities.begin(), s.probabilities.end(), off);
  const std::size_t plane = labels.size();
  for (std::size_t i = 0; i < plane; ++i) {
    const int c = labels[i];
    if (c >= mapping.numClasses()) {
      return makeError("label mapping '{}' has {} classes but the network returned class {}",
                       mapping.label_set, mapping.numClasses(), c);
    }
    s.probabilities[static_cast<std::size_t>(planeOf(mapping.categoryOf(c))) * plane + i] = on;
  }
  updateLabelsFromProbabilities(s);
  return s;
}

}  // namespace

void updateLabelsFromProbabilities(CategorySegmentation& s) {
  const std::size_t plane = static_cast<std::size_t>(s.width_px) * s.height_px;
  s.labels = Image<std::uint8_t>(s.width_px, s.height_px, kUnknownLabel);
  s.confidence = Image<float>(s.width_px, s.height_px, 0.0f);
  for (std::size_t i = 0; i < plane; ++i) {
    int best = 0;
    float best_p = s.probabilities[i];
    for (int k = 1; k < kNumCategoryPlanes; ++k) {
      const float p = s.probabilities[static_cast<std::size_t>(k) * plane + i];
      if (p > best_p) {
        best_p = p;
        best = k;
      }
    }
    s.labels[i] = best == kUnknownPlane ? kUnknownLabel : static_cast<std::uint8_t>(best);
    s.confidence[i] = best_p;
  }
}

Expected<CategorySegmentation> categoriesAtNetworkResolution(const ClassOutput& output,
                                                             const LabelMapping& mapping,
                                                             float softmax_temperature,
                                                             const CategoryOptions& options) {
  if (output.num_classes > mapping.numClasses()) {
    return makeError("label mapping '{}' has {} classes but the network has {}", mapping.label_set,
                     mapping.numClasses(), output.num_classes);
  }
  if (output.scores.empty()) return fromLabels(output.labels, mapping, options.label_confidence);

  const int w = output.width_px;
  const int h = output.height_px;
  const std::size_t plane = static_cast<std::size_t>(w) * h;
  if (output.scores.size() != plane * static_cast<std::size_t>(output.num_classes)) {
    return makeError("network output holds {} scores, expected {} classes x {}x{}",
                     output.scores.size(), output.num_classes, w, h);
  }
  const float temperature =
      options.softmax_temperature > 0.0f ? options.softmax_temperature : softmax_temperature;
  const double inv_t = 1.0 / std::max(temperature, 1e-6f);
  auto scoreMat = [&](int c) {
    return cv::Mat(h, w, CV_32F,
                   const_cast<float*>(output.scores.data() + plane * static_cast<std::size_t>(c)));
  };
  // Softmax with the per-pixel maximum subtracted, so exp never overflows; cv::exp is vectorized.
  cv::Mat max_score = scoreMat(0).clone();
  for (int c = 1; c < output.num_classes; ++c) cv::max(max_score, scoreMat(c), max_score);
  CategorySegmentation s = emptySegmentation(w, h);
  std::vector<cv::Mat> planes;
  for (int k = 0; k < kNumCategoryPlanes; ++k) {
    planes.emplace_back(h, w, CV_32F, s.probabilities.data() + plane * static_cast<std::size_t>(k));
  }
  cv::Mat total(h, w, CV_32F, cv::Scalar(0.0f));
  cv::Mat e;
  for (int c = 0; c < output.num_classes; ++c) {
    cv::subtract(scoreMat(c), max_score, e);
    e.convertTo(e, CV_32F, inv_t);
    cv::exp(e, e);
    planes[static_cast<std::size_t>(planeOf(mapping.categoryOf(c)))] += e;
    total += e;
  }
  for (auto& p : planes) cv::divide(p, total, p);
  updateLabelsFromProbabilities(s);
  return s;
}

namespace {
/// Bilinear sampling of strided planes: destination pixel (u, v) is input pixel
/// x = (u + 0.5) content_w / width - 0.5 (centers aligned, as cv::resize), which a stride-s
/// output holds at x / s; beyond the last output pixel the edge value repeats, as in TFLite.
void resizeStrided(const CategorySegmentation& network, int content_width_px, int content_height_px,
                   int stride, bool half_pixel, CategorySegmentation& s) {
  const int w = s.width_px;
  const int h = s.height_px;
  cv::Mat map_x(h, w, CV_32F);
  cv::Mat map_y(h, w, CV_32F);
  const double sx = static_cast<double>(content_width_px) / w;
  const double sy = static_cast<double>(content_height_px) / h;
  // Input pixel centre c (in input pixels) is output coordinate c / stride, or
  // (c + 0.5) / stride - 0.5 for half-pixel outputs.
  const double shift = half_pixel ? 0.5 / stride - 0.5 : 0.0;
  for (int v = 0; v < h; ++v) {
    const auto y = static_cast<float>(std::max(0.0, ((v + 0.5) * sy - 0.5) / stride + shift));
    auto* mx = map_x.ptr<float>(v);
    auto* my = map_y.ptr<float>(v);
    for (int u = 0; u < w; ++u) {
      mx[u] = static_cast<float>(std::max(0.0, ((u + 0.5) * sx - 0.5) / stride + shift));
      my[u] = y;
    }
  }
  const std::size_t src_plane = static_cast<std::size_t>(network.width_px) * network.height_px;
  const std::size_t dst_plane = static_cast<std::size_t>(w) * h;
  for (int k = 0; k < kNumCategoryPlanes; ++k) {
    const cv::Mat src(network.height_px, network.width_px, CV_32F,
                      const_cast<float*>(network.probabilities.data() + src_plane * k));
    cv::Mat dst(h, w, CV_32F, s.probabilities.data() + dst_plane * k);
    cv::remap(src, dst, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  }
}
}  // namespace

CategorySegmentation resizeToImage(const CategorySegmentation& network, int content_width_px,
                                   int content_height_px, int width_px, int height_px, int stride,
                                   bool half_pixel) {
  CategorySegmentation s = emptySegmentation(width_px, height_px);
  if (stride > 1) {
    resizeStrided(network, content_width_px, content_height_px, stride, half_pixel, s);
    updateLabelsFromProbabilities(s);
    return s;
  }
  const std::size_t src_plane = static_cast<std::size_t>(network.width_px) * network.height_px;
  const std::size_t dst_plane = static_cast<std::size_t>(width_px) * height_px;
  const cv::Rect content(0, 0, std::min(content_width_px, network.width_px),
                         std::min(content_height_px, network.height_px));
  for (int k = 0; k < kNumCategoryPlanes; ++k) {
    const cv::Mat src(network.height_px, network.width_px, CV_32F,
                      const_cast<float*>(network.probabilities.data() + src_plane * k));
    cv::Mat dst(height_px, width_px, CV_32F, s.probabilities.data() + dst_plane * k);
    // INTER_LINEAR aligns pixel centers (x_src = (x + 0.5) * scale - 0.5): no shift. Convex
    // weights keep every pixel's probabilities summing to 1.
    cv::resize(src(content), dst, dst.size(), 0, 0, cv::INTER_LINEAR);
  }
  updateLabelsFromProbabilities(s);
  return s;
}

Expected<CategorySegmentation> categoriesFromOutput(const ClassOutput& output,
                                                    const LabelMapping& mapping,
                                                    float softmax_temperature, int width_px,
                                                    int height_px, const CategoryOptions& options) {
  if (output.scores.empty()) {
    // Class maps are resized nearest-neighbour before mapping: interpolating class ids is
    // meaningless, and center-aligned nearest does not shift regions.
    const Image<std::uint16_t> labels = resizeLabelsNearest(
        output.labels, output.content_width_px, output.content_height_px, width_px, height_px);
    return fromLabels(labels, mapping, options.label_confidence);
  }
  // Scores: softmax and category sums at network resolution (C planes -> 9), then 9 planes are
  // resized instead of C (151 for ade150), and argmax comes last so boundaries are sub-pixel.
  auto network = categoriesAtNetworkResolution(output, mapping, softmax_temperature, options);
  if (!network) return network.error();
  return resizeToImage(*network, output.content_width_px, output.content_height_px, width_px,
                       height_px, output.stride, output.half_pixel);
}

Expected<CategorySegmentation> segmentCategories(Segmenter& segmenter, const Image<Rgb8>& image,
                                                 const LabelMapping& mapping,
                                                 const CategoryOptions& options) {
  auto output = segmenter.segment(image);
  if (!output) return output.error();
  return categoriesFromOutput(*output, mapping, segmenter.manifest().softmax_temperature,
                              image.width(), image.height(), options);
}

}  // namespace sonomap::perception
