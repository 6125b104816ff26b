#pragma once
// A semantic segmentation network behind one interface: image in, per-class output at the
// network's own resolution out, plus the region of that output that covers the image.

#include <cstdint>
#include <memory>
#include <vector>

#include "sonomap/core/error.hpp"
#include "sonomap/core/image.hpp"
#include "sonomap/perception/model_manifest.hpp"

namespace sonomap::perception {

/// Raw network output at network resolution.
struct ClassOutput {
  int num_classes = 0;
  int width_px = 0;   ///< network output width
  int height_px = 0;  ///< network output height
  /// The part of the network input that shows the image (all of it for kStretch, the top-left
  /// part for kLetterbox), in input pixels; resizing back maps it onto the source image.
  int content_width_px = 0;
  int content_height_px = 0;
  /// Output pixel (x, y) sits on input pixel (stride x, stride y); content is in output pixels
  /// times the stride, i.e. in input pixels.
  int stride = 1;
  /// With stride > 1: output pixel x sits on input pixel stride * (x + 0.5) - 0.5 instead of
  /// stride * x (OutputSampling::kHalfPixel).
  bool half_pixel = false;
  /// [class][y][x] scores (OutputKind::kScores); empty for label outputs.
  std::vector<float> scores;
  /// Class index per pixel: the network's labels, or argmax of scores.
  Image<std::uint16_t> labels;
};

class Segmenter {
 public:
  virtual ~Segmenter() = default;
  /// Runs the network on `image` (any size). Errors: empty image, unexpected output shape.
  [[nodiscard]] virtual Expected<ClassOutput> segment(const Image<Rgb8>& image) = 0;
  /// The manifest the segmenter was built from.
  [[nodiscard]] virtual const ModelManifest& manifest() const = 0;
};

struct OnnxSegmenterOptions {
  int num_threads = 1;  ///< OpenCV DNN worker threads (cv::setNumThreads before each forward)
  /// Run one forward pass on a grey image at load, so that a manifest whose input size or class
  /// count the model does not match fails here rather than at the first frame (costs one
  /// inference). segment() checks the output shape on every call either way.
  bool validate_on_load = false;
};

/// Loads an ONNX model with OpenCV DNN as `info` describes it. Errors: model file missing,
/// corrupt ONNX, input name unknown to the graph, output shape not what the manifest says.
[[nodiscard]] Expected<std::unique_ptr<Segmenter>> createOnnxSegmenter(
    const ModelInfo& info, const OnnxSegmenterOptions& options = {});

}  // namespace sonomap::perception
