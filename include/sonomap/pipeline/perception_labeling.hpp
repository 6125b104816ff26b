#pragma once
// The perception chain of a mapping run (`sonomap map`, `demo`, `eval`, `bench pipeline`, the
// Python module): a network, the label mapping and the cloud segmentation options built from the
// run's config, as a CloudLabeler for mapGeometry / runRealtime.

#include <cstddef>
#include <filesystem>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "sonomap/core/error.hpp"
#include "sonomap/core/image.hpp"
#include "sonomap/perception/cloud_segmentation.hpp"
#include "sonomap/perception/label_mapping.hpp"
#include "sonomap/perception/segmenter.hpp"
#include "sonomap/pipeline/geometry_mapping.hpp"
#include "sonomap/pipeline/map_config.hpp"

namespace sonomap::pipeline {

/// The perception chain (project, fill holes, CNN, categories, CRF, points) with running totals
/// of its stage times. Thread-safe: one frame at a time goes through the network.
class PerceptionLabeling {
 public:
  /// The model named in `config`, or perception::kDefaultModelName, searched in `models_dirs`,
  /// the user folder (perception::userModelsDir) and the default search directories. nullptr
  /// when labels are off, or when the default model is not installed (then `warning`, if given,
  /// says so); a named model that cannot be loaded is an error.
  static Expected<std::shared_ptr<PerceptionLabeling>> create(
      const MapConfig::Perception& config, std::string* warning = nullptr,
      const std::vector<std::filesystem::path>& models_dirs = {});

  /// The labeler for the pipeline. Frames whose index is in `render_frames` also get a figure
  /// (image, CNN, CRF) written to `frames_dir`/frame_NNNNNN.png.
  [[nodiscard]] CloudLabeler labeler(std::set<std::size_t> render_frames = {},
                                     std::filesystem::path frames_dir = {});
  /// The same labels in two stages (SessionOptions::staged_labeler): the network first, the CRF
  /// and the point labels in the finisher. The projection path runs whole in the first stage.
  [[nodiscard]] StagedCloudLabeler stagedLabeler(std::set<std::size_t> render_frames = {},
                                                 std::filesystem::path frames_dir = {});

  /// The network's own labels for `image` at its resolution (CNN and categories, no CRF): what
  /// `sonomap segment` gives, the ceiling the 3-D labels are compared with.
  [[nodiscard]] Expected<Image<std::uint8_t>> networkLabels(const Image<Rgb8>& image);

  [[nodiscard]] std::string description() const;
  [[nodiscard]] perception::PerceptionTimes totals() const;
  [[nodiscard]] std::size_t frames() const;
  [[nodiscard]] std::vector<std::string> figuresWritten() const;

 private:
  PerceptionLabeling() = default;
  Status label(const Frame& frame, PointCloud& cloud_S, bool figure,
               const std::filesystem::path& frames_dir);
  Expected<LabelFinisher> labelNetworkFirst(const Frame& frame, PointCloud& cloud_S, bool figure,
                                            const std::filesystem::path& frames_dir);
  [[nodiscard]] bool usesColorImage(const Frame& frame, const PointCloud& cloud_S) const;
  /// Label weights, totals and the frame figure of one labelled frame.
  Status record(std::size_t frame_index, const perception::CloudSegmentation& result,
                PointCloud& cloud, bool color_path, bool figure,
                const std::filesystem::path& frames_dir);

  std::unique_ptr<perception::Segmenter> segmenter_;
  perception::LabelMapping mapping_;
  perception::CloudSegmentationOptions options_;
  std::string model_name_;
  LabelSource label_source_ = LabelSource::kColor;
  LabelFusion fusion_ = LabelFusion::kCount;
  mutable std::mutex mutex_;
  perception::PerceptionTimes totals_;
  std::size_t frames_ = 0;
  std::vector<std::string> figures_;
};

}  // namespace sonomap::pipeline
