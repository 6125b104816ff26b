#include "sonomap/pipeline/perception_labeling.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "sonomap/perception/model_manifest.hpp"
#include "sonomap/perception/rgbd_segmentation.hpp"
#include "sonomap/render/annotate.hpp"
#include "sonomap/render/figures.hpp"

namespace sonomap::pipeline {

Expected<std::shared_ptr<PerceptionLabeling>> PerceptionLabeling::create(
    const MapConfig::Perception& config, std::string* warning,
    const std::vector<std::filesystem::path>& models_dirs) {
  if (!config.enabled) return std::shared_ptr<PerceptionLabeling>();
  const std::string name = config.model.empty() ? perception::kDefaultModelName : config.model;
  std::vector<std::filesystem::path> dirs = models_dirs;
  dirs.push_back(perception::userModelsDir());
  auto info = perception::resolveModel(name, dirs);
  if (!info && config.model.empty()) {
    if (warning != nullptr) {
      *warning = fmt::format(
          "default model not available ({}); mapping geometry and color only (pass --model, or "
          "--no-labels to silence this)",
          info.error().message);
    }
    return std::shared_ptr<PerceptionLabeling>();
  }
  if (!info) return info.error();
  std::shared_ptr<PerceptionLabeling> labeling(new PerceptionLabeling());
  auto mapping =
      perception::loadLabelMappingFor(info->manifest.label_set, info->manifest.num_classes);
  if (!mapping) return mapping.error();
  labeling->mapping_ = std::move(*mapping);
  perception::OnnxSegmenterOptions seg_options;
  seg_options.num_threads = config.cnn_threads;
  // A model that does not match its manifest fails before the first frame, and the first (slow,
  // allocating) inference does not land on a real-time keyframe.
  seg_options.validate_on_load = true;
  auto segmenter = perception::createOnnxSegmenter(*info, seg_options);
  if (!segmenter) return segmenter.error();
  labeling->segmenter_ = std::move(*segmenter);
  auto& o = labeling->options_;
  o.projection.width_px = config.image_width_px;
  o.projection.height_px = config.image_height_px;
  o.use_geometric_prior = config.geometric_prior;
  o.use_crf = config.crf;
  o.crf.crf.iterations = config.crf_iterations;
  o.crf.crf.gaussian_compat = static_cast<float>(config.crf_gaussian_weight);
  o.crf.crf.bilateral_compat = static_cast<float>(config.crf_bilateral_weight);
  o.crf.crf.bilateral_sxy_px = static_cast<float>(config.crf_bilateral_sxy_px);
  o.crf.crf.bilateral_srgb = static_cast<float>(config.crf_bilateral_srgb);
  o.crf.crf.position_weight = static_cast<float>(config.crf_position_weight);
  o.crf.crf.position_sxy_px = static_cast<float>(config.crf_position_sxy_px);
  o.crf.crf.position_sxyz_m = static_cast<float>(config.crf_position_sxyz_m);
  labeling->label_source_ = config.label_source;
  labeling->fusion_ = config.fusion;
  o.crf.crf.pairwise = config.crf_mode == CrfMode::kLab ? perception::CrfPairwise::kLabBell
                                                        : perception::CrfPairwise::kRgbBilateral;
  labeling->model_name_ = info->manifest.name;
  return labeling;
}

std::string PerceptionLabeling::description() const {
  // The kernels that are on (weight > 0), so the line says what actually runs.
  std::string crf = "no CRF";
  if (options_.use_crf) {
    const perception::DenseCrfOptions& k = options_.crf.crf;
    std::vector<std::string> kernels;
    if (k.pairwise == perception::CrfPairwise::kLabBell) {
      if (k.lab_weight > 0.0f) kernels.emplace_back("CIELAB (Bell et al.)");
    } else {
      if (k.gaussian_compat > 0.0f) kernels.emplace_back("smoothness");
      if (k.bilateral_compat > 0.0f) kernels.emplace_back("RGB appearance");
    }
    if (k.position_weight > 0.0f) kernels.emplace_back("3-D position");
    crf = "dense CRF (" +
          (kernels.empty() ? std::string("no kernels")
                           : fmt::format("{}", fmt::join(kernels, " + "))) +
          ")";
  }
  if (options_.use_geometric_prior) crf = "geometric prior, " + crf;
  if (fusion_ == LabelFusion::kConfidence) crf += ", confidence-weighted fusion";
  const char* image = label_source_ == LabelSource::kColor
                          ? "segmentations of the sensor's color images (clouds: rebuilt by "
                            "projection)"
                          : "images rebuilt from the cloud";
  return fmt::format("{} on {}x{} {}, {}", model_name_, options_.projection.width_px,
                     options_.projection.height_px, image, crf);
}

Expected<Image<std::uint8_t>> PerceptionLabeling::networkLabels(const Image<Rgb8>& image) {
  std::lock_guard lock(mutex_);
  auto seg = perception::segmentCategories(*segmenter_, image, mapping_, options_.categories);
  if (!seg) return seg.error();
  return std::move(seg->labels);
}

perception::PerceptionTimes PerceptionLabeling::totals() const {
  std::lock_guard lock(mutex_);
  return totals_;
}
std::size_t PerceptionLabeling::frames() const {
  std::lock_guard lock(mutex_);
  return frames_;
}
std::vector<std::string> PerceptionLabeling::figuresWritten() const {
  std::lock_guard lock(mutex_);
  return figures_;
}

Status PerceptionLabeling::label(const Frame& frame, PointCloud& cloud_S, bool figure,
                                 const std::filesystem::path& frames_dir) {
  perception::CloudSegmentationOptions options = options_;
  options.keep_before_crf = figure;
  const bool color_path = usesColorImage(frame, cloud_S);
  Expected<perception::CloudSegmentation> result = makeError("not labelled");
  {
    std::lock_guard lock(mutex_);  // one network
    // Organized frames (color image + pixel index) are labelled from the camera image itself
    // unless the projection path is asked for; unorganized clouds always go through eq. (1).
    result =
        color_path
            ? perception::segmentColorImage(cloud_S, frame.color, frame.depth_m, frame.intrinsics,
                                            *segmenter_, mapping_, options)
            : perception::segmentCloud(cloud_S, frame.intrinsics, *segmenter_, mapping_, options);
  }
  if (!result) return makeError("frame {}: {}", frame.index, result.error().message);
  return record(frame.index, *result, cloud_S, color_path, figure, frames_dir);
}

bool PerceptionLabeling::usesColorImage(const Frame& frame, const PointCloud& cloud_S) const {
  const bool organized = !frame.color.empty() && cloud_S.pixel_index.size() == cloud_S.size();
  return label_source_ == LabelSource::kColor && organized;
}

Status PerceptionLabeling::record(std::size_t frame_index,
                                  const perception::CloudSegmentation& result, PointCloud& cloud,
                                  bool color_path, bool figure,
                                  const std::filesystem::path& frames_dir) {
  if (fusion_ == LabelFusion::kConfidence) {
    // 1 + 15 x confidence: a confident label outvotes up to 16 unsure ones in its voxel.
    cloud.label_weights.resize(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const float c = std::clamp(result.point_confidence[i], 0.0f, 1.0f);
      cloud.label_weights[i] = static_cast<std::uint8_t>(1 + std::lround(15.0f * c));
    }
  }
  std::lock_guard lock(mutex_);
  const auto& t = result.times;
  totals_.projection_ms += t.projection_ms;
  totals_.hole_filling_ms += t.hole_filling_ms;
  totals_.cnn_ms += t.cnn_ms;
  totals_.crf_ms += t.crf_ms;
  totals_.labeling_ms += t.labeling_ms;
  ++frames_;
  if (!figure) return {};
  render::FramePanelOptions panel;
  panel.title = fmt::format("frame {} ({})", frame_index, model_name_);
  if (color_path) panel.image_label = "(a) the sensor's color image";
  if (options_.use_geometric_prior) panel.before_label = "(b) CNN + geometric prior";
  auto image = render::renderFramePanels(
      result.image, result.before_crf ? &*result.before_crf : nullptr, result.segmentation, panel);
  if (!image) return makeError("frame {}: figure: {}", frame_index, image.error().message);
  const std::string name = fmt::format("frame_{:06d}.png", frame_index);
  std::error_code ec;
  std::filesystem::create_directories(frames_dir, ec);
  if (Status s = render::writePng(*image, frames_dir / name); !s) return s;
  figures_.push_back((frames_dir.filename() / name).string());
  return {};
}

Expected<LabelFinisher> PerceptionLabeling::labelNetworkFirst(
    const Frame& frame, PointCloud& cloud_S, bool figure, const std::filesystem::path& frames_dir) {
  if (!usesColorImage(frame, cloud_S)) {
    // The projection path is not split: all of it runs now.
    if (Status s = label(frame, cloud_S, figure, frames_dir); !s) return s.error();
    return LabelFinisher{};
  }
  perception::CloudSegmentationOptions options = options_;
  options.keep_before_crf = figure;
  Expected<perception::ColorSegmentationStage> stage = makeError("not segmented");
  {
    std::lock_guard lock(mutex_);  // one network
    stage = perception::segmentColorImageNetwork(cloud_S, frame.color, frame.depth_m,
                                                 frame.intrinsics, *segmenter_, mapping_, options);
  }
  if (!stage) return makeError("frame {}: {}", frame.index, stage.error().message);
  auto state = std::make_shared<perception::ColorSegmentationStage>(std::move(stage).value());
  return LabelFinisher(
      [this, state, options, figure, frames_dir, index = frame.index](PointCloud& cloud) -> Status {
        auto result = perception::finishColorSegmentation(std::move(*state), cloud, options);
        if (!result) return makeError("frame {}: {}", index, result.error().message);
        return record(index, *result, cloud, true, figure, frames_dir);
      });
}

CloudLabeler PerceptionLabeling::labeler(std::set<std::size_t> render_frames,
                                         std::filesystem::path frames_dir) {
  return [this, render_frames = std::move(render_frames), frames_dir = std::move(frames_dir)](
             const Frame& frame, PointCloud& cloud_S) -> Status {
    return label(frame, cloud_S, render_frames.contains(frame.index), frames_dir);
  };
}

StagedCloudLabeler PerceptionLabeling::stagedLabeler(std::set<std::size_t> render_frames,
                                                     std::filesystem::path frames_dir) {
  return [this, render_frames = std::move(render_frames), frames_dir = std::move(frames_dir)](
             const Frame& frame, PointCloud& cloud_S) -> Expected<LabelFinisher> {
    return labelNetworkFirst(frame, cloud_S, render_frames.contains(frame.index), frames_dir);
  };
}

}  // namespace sonomap::pipeline
