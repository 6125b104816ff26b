#include <algorithm>
#include <cmath>
#include <cstring>

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "sonomap/perception/ensemble_segmenter.hpp"
#include "sonomap/perception/segmenter.hpp"

namespace sonomap::perception {

namespace {

std::string shapeText(const cv::Mat& m) {
  std::string s = "[";
  for (int i = 0; i < m.dims; ++i) {
    if (i > 0) s += ',';
    s += std::to_string(m.size[i]);
  }
  s += ']';
  return s;
}

class OnnxSegmenter final : public Segmenter {
 public:
  OnnxSegmenter(ModelInfo info, cv::dnn::Net net, std::string output_layer,
                OnnxSegmenterOptions options)
      : info_(std::move(info)),
        net_(std::move(net)),
        output_layer_(std::move(output_layer)),
        options_(options) {}

  const ModelManifest& manifest() const override { return info_.manifest; }

  Expected<ClassOutput> segment(const Image<Rgb8>& image) override {
    if (image.empty()) return makeError("{}: cannot segment an empty image", what());
    const ModelManifest& m = info_.manifest;
    const int in_w = m.input_width_px;
    const int in_h = m.input_height_px;

    // Rgb8 is R, G, B in memory; wrap without copying.
    const cv::Mat rgb(image.height(), image.width(), CV_8UC3,
                      const_cast<Rgb8*>(image.data()));  // NOLINT: read only
    int content_w = in_w;
    int content_h = in_h;
    if (m.resize == ResizePolicy::kLetterbox) {
      const double scale = std::min(static_cast<double>(in_w) / image.width(),
                                    static_cast<double>(in_h) / image.height());
      content_w = std::clamp(static_cast<int>(std::lround(image.width() * scale)), 1, in_w);
      content_h = std::clamp(static_cast<int>(std::lround(image.height() * scale)), 1, in_h);
    }
    cv::Mat resized;
    cv::resize(rgb, resized, cv::Size(content_w, content_h), 0, 0, cv::INTER_LINEAR);
    if (m.color_order == ColorOrder::kBgr) cv::cvtColor(resized, resized, cv::COLOR_RGB2BGR);
    cv::Mat scaled;
    const double gain = (m.input_max - m.input_min) / 255.0;
    resized.convertTo(scaled, CV_32FC3, gain, m.input_min);
    cv::Mat padded(in_h, in_w, CV_32FC3, cv::Scalar::all(m.pad_value));
    scaled.copyTo(padded(cv::Rect(0, 0, content_w, content_h)));

    cv::Mat blob;
    if (m.input_layout == InputLayout::kNhwc) {
      // cv::dnn::blobFromImage would make NCHW; an HWC float image already is NHWC memory.
      const int dims[] = {1, in_h, in_w, 3};
      blob = cv::Mat(4, dims, CV_32F);
      std::memcpy(blob.ptr<float>(), padded.ptr<float>(), sizeof(float) * 3 * in_w * in_h);
    } else {
      const int dims[] = {1, 3, in_h, in_w};
      blob = cv::Mat(4, dims, CV_32F);
      std::vector<cv::Mat> planes;
      for (int c = 0; c < 3; ++c) planes.emplace_back(in_h, in_w, CV_32F, blob.ptr<float>(0, c));
      cv::split(padded, planes);
    }

    cv::Mat out;
    try {
      cv::setNumThreads(std::max(1, options_.num_threads));
      net_.setInput(blob, m.input_name);
      out = output_layer_.empty() ? net_.forward() : net_.forward(output_layer_);
    } catch (const cv::Exception& e) {
      return makeError(
          "{}: inference failed for input \"{}\" {} ({}); check the manifest's input name, size "
          "and layout against the model: {}",
          what(), m.input_name, shapeText(blob),
          m.input_layout == InputLayout::kNhwc ? "NHWC" : "NCHW", e.what());
    }
    if (out.type() != CV_32F) return makeError("{}: output is not float32", what());
    return decode(out, content_w, content_h);
  }

 private:
  std::string what() const {
    return fmt::format("{} (manifest {})", info_.model_path.string(),
                       info_.manifest.manifest_path.string());
  }

  Expected<ClassOutput> decode(const cv::Mat& out, int content_w_in, int content_h_in) const {
    const ModelManifest& m = info_.manifest;
    ClassOutput result;
    result.num_classes = m.num_classes;
    int out_h = 0, out_w = 0;
    if (m.output_kind == OutputKind::kScores) {
      if (out.dims != 4 || out.size[0] != 1 || out.size[1] != m.num_classes) {
        return makeError("{}: output shape {} is not the [1,{},H,W] scores the manifest describes",
                         what(), shapeText(out), m.num_classes);
      }
      out_h = out.size[2];
      out_w = out.size[3];
    } else {
      const bool three = out.dims == 3 && out.size[0] == 1;
      const bool four = out.dims == 4 && out.size[0] == 1 && out.size[1] == 1;
      if (!three && !four) {
        return makeError("{}: output shape {} is not the [1,H,W] label map the manifest describes",
                         what(), shapeText(out));
      }
      out_h = out.size[out.dims - 2];
      out_w = out.size[out.dims - 1];
    }
    // A fully convolutional net fed another size answers at that size; a fixed-size graph does
    // not, and its output then disagrees with the manifest.
    const int stride = m.output_stride;
    if (out_w * stride != m.input_width_px || out_h * stride != m.input_height_px) {
      return makeError(
          "{}: output is {}x{} but the manifest's input is {}x{} with output stride {}; the "
          "manifest's input size or stride does not match the model",
          what(), out_w, out_h, m.input_width_px, m.input_height_px, stride);
    }
    result.width_px = out_w;
    result.height_px = out_h;
    result.stride = stride;
    result.half_pixel = m.output_sampling == OutputSampling::kHalfPixel;
    result.content_width_px = content_w_in;
    result.content_height_px = content_h_in;
    result.labels = Image<std::uint16_t>(out_w, out_h);
    const std::size_t plane = static_cast<std::size_t>(out_w) * out_h;
    const float* data = out.ptr<float>();
    if (m.output_kind == OutputKind::kScores) {
      result.scores.assign(data, data + plane * static_cast<std::size_t>(m.num_classes));
      std::vector<float> best(data, data + plane);
      for (int c = 1; c < m.num_classes; ++c) {
        const float* s = data + plane * static_cast<std::size_t>(c);
        for (std::size_t i = 0; i < plane; ++i) {
          if (s[i] > best[i]) {
            best[i] = s[i];
            result.labels[i] = static_cast<std::uint16_t>(c);
          }
        }
      }
      for (std::size_t i = 0; i < plane; ++i) {
        if (!std::isfinite(best[i])) return makeError("{}: output has non-finite scores", what());
      }
    } else {
      for (std::size_t i = 0; i < plane; ++i) {
        const float v = data[i];
        if (!(v >= 0.0f) || v >= static_cast<float>(m.num_classes) || v != std::floor(v)) {
          return makeError("{}: output label {} at pixel {} is not a class index in 0..{}", what(),
                           v, i, m.num_classes - 1);
        }
        result.labels[i] = static_cast<std::uint16_t>(v);
      }
    }
    return result;
  }

  ModelInfo info_;
  cv::dnn::Net net_;
  std::string output_layer_;  ///< empty: the graph's output
  OnnxSegmenterOptions options_;
};

/// The OpenCV layer computing the ONNX tensor `name`: OpenCV 4.6 names a layer after its node's
/// first output, prefixed "onnx_node_output_0!" unless that output is a graph output. Forwarding
/// to an inner tensor runs only the layers it depends on (e.g. skips a final upsampling).
std::string outputLayerOf(const cv::dnn::Net& net, const std::string& name) {
  if (name.empty()) return name;
  for (const std::string& candidate : {name, "onnx_node_output_0!" + name}) {
    if (net.getLayerId(candidate) >= 0) return candidate;
  }
  return {};
}

}  // namespace

Expected<std::unique_ptr<Segmenter>> createOnnxSegmenter(const ModelInfo& info,
                                                         const OnnxSegmenterOptions& options) {
  if (!info.members.empty()) return createEnsembleSegmenter(info, options);
  const auto& path = info.model_path;
  if (path.empty()) {
    return makeError("model \"{}\": model file \"{}\" was not found", info.manifest.name,
                     info.manifest.file);
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return makeError("{}: model file not found", path.string());
  }
  if (info.manifest.input_width_px <= 0 || info.manifest.input_height_px <= 0 ||
      info.manifest.num_classes <= 0) {
    return makeError("{}: manifest has no input size or class count",
                     info.manifest.manifest_path.string());
  }
  cv::dnn::Net net;
  try {
    net = cv::dnn::readNetFromONNX(path.string());
  } catch (const cv::Exception& e) {
    return makeError("{}: not a model OpenCV DNN can read (corrupt or unsupported ONNX): {}",
                     path.string(), e.what());
  } catch (const std::exception& e) {
    return makeError("{}: cannot read the model: {}", path.string(), e.what());
  }
  if (net.empty()) return makeError("{}: the model has no layers", path.string());
  net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  const std::string& output_name = info.manifest.output_name;
  std::string output_layer = outputLayerOf(net, output_name);
  if (!output_name.empty() && output_layer.empty()) {
    return makeError("{}: the manifest {} names output \"{}\", which is no tensor of the model",
                     path.string(), info.manifest.manifest_path.string(), output_name);
  }
  auto segmenter =
      std::make_unique<OnnxSegmenter>(info, std::move(net), std::move(output_layer), options);
  if (options.validate_on_load) {
    const Image<Rgb8> grey(info.manifest.input_width_px, info.manifest.input_height_px,
                           Rgb8{128, 128, 128});
    auto probe = segmenter->segment(grey);
    if (!probe) return probe.error();
  }
  return std::unique_ptr<Segmenter>(std::move(segmenter));
}

}  // namespace sonomap::perception
