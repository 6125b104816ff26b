#include "sonomap/perception/ensemble_segmenter.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace sonomap::perception {

namespace {

/// Softmax over the classes of [class][y][x] scores, in place.
void softmaxInPlace(std::vector<float>& scores, int num_classes, std::size_t plane,
                    float temperature) {
  const float inv_t = 1.0f / temperature;
  for (std::size_t i = 0; i < plane; ++i) {
    float best = -std::numeric_limits<float>::infinity();
    for (int c = 0; c < num_classes; ++c) best = std::max(best, scores[c * plane + i]);
    float sum = 0.0f;
    for (int c = 0; c < num_classes; ++c) {
      float& s = scores[c * plane + i];
      s = std::exp((s - best) * inv_t);
      sum += s;
    }
    for (int c = 0; c < num_classes; ++c) scores[c * plane + i] /= sum;
  }
}

/// Input-pixel coordinate of output pixel x, and back (ClassOutput::stride, half_pixel).
double inputOf(double x, int stride, bool half_pixel) {
  return half_pixel ? stride * (x + 0.5) - 0.5 : stride * x;
}
double outputOf(double p, int stride, bool half_pixel) {
  return half_pixel ? (p + 0.5) / stride - 0.5 : p / stride;
}

class EnsembleSegmenter final : public Segmenter {
 public:
  EnsembleSegmenter(ModelManifest manifest, std::vector<std::unique_ptr<Segmenter>> members)
      : manifest_(std::move(manifest)), members_(std::move(members)) {}

  const ModelManifest& manifest() const override { return manifest_; }

  Expected<ClassOutput> segment(const Image<Rgb8>& image) override {
    std::vector<ClassOutput> outputs;
    std::vector<float> temperatures;
    for (const auto& member : members_) {
      auto out = member->segment(image);
      if (!out) return out.error();
      outputs.push_back(std::move(out).value());
      temperatures.push_back(member->manifest().softmax_temperature);
    }
    return averageClassProbabilities(outputs, temperatures);
  }

 private:
  ModelManifest manifest_;
  std::vector<std::unique_ptr<Segmenter>> members_;
};

}  // namespace

Expected<ModelInfo> ensembleModelInfo(std::vector<ModelInfo> members) {
  if (members.size() < 2) return makeError("a model ensemble needs at least two models");
  const ModelManifest& first = members.front().manifest;
  ModelInfo info;
  ModelManifest& m = info.manifest;
  m = first;
  m.name.clear();
  m.description = "equal-weight average of the class probabilities of";
  std::size_t finest = 0;
  for (std::size_t i = 0; i < members.size(); ++i) {
    const ModelManifest& k = members[i].manifest;
    const std::string where = fmt::format("model ensemble: member \"{}\"", k.name);
    if (!members[i].members.empty()) return makeError("{} is itself an ensemble", where);
    if (k.output_kind != OutputKind::kScores) {
      return makeError("{} outputs labels; only score outputs can be averaged", where);
    }
    if (k.label_set != first.label_set || k.num_classes != first.num_classes) {
      return makeError("{} has {} classes of label set \"{}\", \"{}\" has {} of \"{}\"", where,
                       k.num_classes, k.label_set, first.name, first.num_classes, first.label_set);
    }
    if (k.input_width_px != first.input_width_px || k.input_height_px != first.input_height_px ||
        k.resize != first.resize) {
      return makeError(
          "{} takes a {}x{} input ({}), \"{}\" a {}x{} one ({}); the members must see the image "
          "the same way",
          where, k.input_width_px, k.input_height_px,
          k.resize == ResizePolicy::kStretch ? "stretch" : "letterbox", first.name,
          first.input_width_px, first.input_height_px,
          first.resize == ResizePolicy::kStretch ? "stretch" : "letterbox");
    }
    if (k.output_stride < members[finest].manifest.output_stride) finest = i;
    m.name += (i > 0 ? "+" : "") + k.name;
    m.description += fmt::format("{} {}", i > 0 ? "," : "", k.name);
  }
  m.file.clear();
  m.output_name.clear();
  m.softmax_temperature = 1.0f;
  m.output_stride = members[finest].manifest.output_stride;
  m.output_sampling = members[finest].manifest.output_sampling;
  m.licence.clear();
  m.source.clear();
  for (std::size_t i = 0; i < members.size(); ++i) {
    const ModelManifest& k = members[i].manifest;
    m.licence += (i > 0 ? "; " : "") + k.licence;
    m.source += (i > 0 ? "; " : "") + k.source;
  }
  m.manifest_path = first.manifest_path;
  info.model_path = members.front().model_path;
  info.members = std::move(members);
  return info;
}

Expected<ClassOutput> averageClassProbabilities(const std::vector<ClassOutput>& outputs,
                                                const std::vector<float>& temperatures) {
  if (outputs.empty() || temperatures.size() != outputs.size()) {
    return makeError("averageClassProbabilities: {} outputs and {} temperatures", outputs.size(),
                     temperatures.size());
  }
  std::size_t finest = 0;
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const ClassOutput& o = outputs[i];
    if (o.scores.empty()) return makeError("model ensemble: output {} has no scores", i);
    if (o.num_classes != outputs[0].num_classes) {
      return makeError("model ensemble: output {} has {} classes, output 0 has {}", i,
                       o.num_classes, outputs[0].num_classes);
    }
    if (o.content_width_px != outputs[0].content_width_px ||
        o.content_height_px != outputs[0].content_height_px) {
      return makeError("model ensemble: output {} covers {}x{} input pixels, output 0 {}x{}", i,
                       o.content_width_px, o.content_height_px, outputs[0].content_width_px,
                       outputs[0].content_height_px);
    }
    if (o.stride < outputs[finest].stride) finest = i;
  }
  const ClassOutput& ref = outputs[finest];
  const int classes = ref.num_classes;
  const std::size_t plane = static_cast<std::size_t>(ref.width_px) * ref.height_px;
  ClassOutput result;
  result.num_classes = classes;
  result.width_px = ref.width_px;
  result.height_px = ref.height_px;
  result.content_width_px = ref.content_width_px;
  result.content_height_px = ref.content_height_px;
  result.stride = ref.stride;
  result.half_pixel = ref.half_pixel;
  result.scores.assign(plane * classes, 0.0f);
  const float weight = 1.0f / static_cast<float>(outputs.size());
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const ClassOutput& o = outputs[i];
    std::vector<float> p = o.scores;
    const std::size_t o_plane = static_cast<std::size_t>(o.width_px) * o.height_px;
    softmaxInPlace(p, classes, o_plane, temperatures[i]);
    const bool same_grid = o.width_px == ref.width_px && o.height_px == ref.height_px &&
                           o.stride == ref.stride && o.half_pixel == ref.half_pixel;
    cv::Mat map_x, map_y;
    if (!same_grid) {
      // Where each reference pixel sits on the input, in this output's pixels.
      map_x.create(ref.height_px, ref.width_px, CV_32F);
      map_y.create(ref.height_px, ref.width_px, CV_32F);
      for (int y = 0; y < ref.height_px; ++y) {
        const auto sy = static_cast<float>(
            outputOf(inputOf(y, ref.stride, ref.half_pixel), o.stride, o.half_pixel));
        for (int x = 0; x < ref.width_px; ++x) {
          map_x.at<float>(y, x) = static_cast<float>(
              outputOf(inputOf(x, ref.stride, ref.half_pixel), o.stride, o.half_pixel));
          map_y.at<float>(y, x) = sy;
        }
      }
    }
    for (int c = 0; c < classes; ++c) {
      float* dst = result.scores.data() + plane * c;
      const float* src = p.data() + o_plane * c;
      if (same_grid) {
        for (std::size_t j = 0; j < plane; ++j) dst[j] += weight * src[j];
        continue;
      }
      const cv::Mat src_m(o.height_px, o.width_px, CV_32F, const_cast<float*>(src));
      cv::Mat sampled;
      cv::remap(src_m, sampled, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
      const auto* s = sampled.ptr<float>();
      for (std::size_t j = 0; j < plane; ++j) dst[j] += weight * s[j];
    }
  }
  // log p: the category stage's softmax (temperature 1) gives the mean probabilities back.
  result.labels = Image<std::uint16_t>(ref.width_px, ref.height_px);
  std::vector<float> best(plane, -1.0f);
  for (int c = 0; c < classes; ++c) {
    float* s = result.scores.data() + plane * c;
    for (std::size_t j = 0; j < plane; ++j) {
      if (s[j] > best[j]) {
        best[j] = s[j];
        result.labels[j] = static_cast<std::uint16_t>(c);
      }
      s[j] = std::log(std::max(s[j], std::numeric_limits<float>::min()));
    }
  }
  return result;
}

Expected<std::unique_ptr<Segmenter>> createEnsembleSegmenter(const ModelInfo& info,
                                                             const OnnxSegmenterOptions& options) {
  if (info.members.empty()) {
    return makeError("model \"{}\" is not an ensemble", info.manifest.name);
  }
  std::vector<std::unique_ptr<Segmenter>> members;
  for (const ModelInfo& member : info.members) {
    auto segmenter = createOnnxSegmenter(member, options);
    if (!segmenter) return segmenter.error();
    members.push_back(std::move(segmenter).value());
  }
  return std::unique_ptr<Segmenter>(
      std::make_unique<EnsembleSegmenter>(info.manifest, std::move(members)));
}

}  // namespace sonomap::perception
