// `sonomap eval labels <dataset>`: maps a dataset with per-frame ground-truth label images and
// scores the labels against them: the network's own 2-D pixel accuracy on the color images (the
// ceiling), the accuracy of the points' labels, and the voxel accuracy of the map's materials.

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "map_config_flags.hpp"
#include "map_run.hpp"
#include "progress.hpp"
#include "sonomap/io/frame_source.hpp"
#include "sonomap/io/rgbd_to_cloud.hpp"
#include "sonomap/io/tum_rgbd.hpp"
#include "sonomap/pipeline/label_evaluation.hpp"

namespace sonomap::app {
namespace {

using pipeline::ConfusionMatrix;

struct EvalArgs {
  std::vector<std::string> datasets;
  ConfigFlags config;
  std::vector<std::string> score_as;
  bool oracle = false;
};

/// A TUM folder whose frames carry their ground-truth label images (Frame::categories).
class LabelledTumSource final : public io::FrameSource {
 public:
  explicit LabelledTumSource(std::unique_ptr<io::TumSource> tum) : tum_(std::move(tum)) {}
  std::size_t size() const override { return tum_->size(); }
  Expected<Frame> read(std::size_t position) const override {
    auto frame = tum_->read(position);
    if (!frame) return frame.error();
    auto labels = tum_->readLabels(position);
    if (!labels) return labels.error();
    frame->categories = std::move(*labels);
    return frame;
  }
  std::string description() const override { return tum_->description() + ", with labels"; }

 private:
  std::unique_ptr<io::TumSource> tum_;
};

/// The dataset with ground truth per frame: TUM folders with labels.txt or labels/, or the
/// synthetic office (whose frames carry their categories).
Expected<std::unique_ptr<io::FrameSource>> openLabelled(const std::string& dataset) {
  if (dataset.rfind("synthetic:", 0) == 0) return io::openDataset(dataset);
  if (!io::looksLikeTum(dataset)) {
    return makeError(
        "{}: eval labels needs ground-truth label images: a TUM RGB-D folder with labels.txt or "
        "a labels/ folder beside depth/ (or synthetic:office[:N])",
        dataset);
  }
  auto tum = io::TumSource::open(dataset);
  if (!tum) return tum.error();
  if (!(*tum)->hasLabels()) {
    return makeError("{}: no ground truth: neither labels.txt nor a labels/ folder", dataset);
  }
  return std::unique_ptr<io::FrameSource>(new LabelledTumSource(std::move(*tum)));
}

nlohmann::json toJson(const ConfusionMatrix& m) {
  nlohmann::json recall = nlohmann::json::object();
  nlohmann::json iou = nlohmann::json::object();
  nlohmann::json rows = nlohmann::json::array();
  for (int c = 0; c < kNumCategories; ++c) {
    std::vector<std::uint64_t> row;
    for (int p = 0; p < ConfusionMatrix::kPredictions; ++p) row.push_back(m.count(c, p));
    rows.push_back(row);
    if (m.truthCount(c) == 0) continue;
    recall[std::string(kCategoryNames[c])] = m.recall(c);
    iou[std::string(kCategoryNames[c])] = m.iou(c);
  }
  return {{"count", m.total()},
          {"accuracy", m.accuracy()},
          {"mean_iou", m.meanIoU()},
          {"recall", recall},
          {"iou", iou},
          {"confusion", rows}};
}

void printSummary(const char* what, const ConfusionMatrix& m) {
  std::printf("%-44s %6.1f %%   mIoU %.3f   (%llu)\n", what, 100.0 * m.accuracy(), m.meanIoU(),
              static_cast<unsigned long long>(m.total()));
}

struct Scores {
  ConfusionMatrix network_pixels;  // the CNN alone on the whole color image
  ConfusionMatrix points;          // the pipeline's labels of the points, before the map
  ConfusionMatrix voxels;          // the map's materials
  std::size_t frames = 0;
};

/// Maps one dataset into its own map and scores it.
Scores evaluateDataset(const std::string& dataset, const pipeline::MapConfig& config,
                       const pipeline::ScoreAs& score_as, PerceptionLabeling* labeling) {
  auto source = orFail(openLabelled(dataset));
  const FrameRange requested = orFail(parseFrameRange(config.input.frames));
  const FrameRange range = orFail(pipeline::clipRange(requested, source->size()));
  std::fprintf(stderr, "sonomap eval labels: %s\n", source->description().c_str());

  map::MapOptions map_options;
  map_options.resolution_m = config.map.resolution_m;
  orFail(map_options.validate());
  map::VoxelMap m(map_options);
  pipeline::VoxelTruth truth(config.map.resolution_m);
  Scores scores;

  const pipeline::CloudLabeler predict = labeling ? labeling->labeler() : pipeline::CloudLabeler();
  pipeline::GeometryMappingOptions options;
  options.frames = range;
  options.cloud.stride_px = config.input.stride_px;
  options.cloud.min_depth_m = config.input.min_depth_m;
  options.cloud.max_depth_m = config.input.max_depth_m;
  options.integration.max_range_m = config.map.max_range_m;
  options.integration.threads = config.map.threads;
  options.integration.ray_subsampling =
      config.map.exact_rays ? map::RaySubsampling::kNone : map::RaySubsampling::kPerEndpointOctant;
  // Called once per frame, in order, on the loading thread: it owns the truth and the matrices.
  options.labeler = [&](const Frame& frame, PointCloud& cloud_S) -> Status {
    if (frame.categories.empty()) {
      return makeError("{}: frame {} has no ground-truth labels", frame.source, frame.index);
    }
    // depthToCloud copied the ground truth onto the points: keep it apart from the prediction.
    std::vector<std::uint8_t> point_truth = cloud_S.categories;
    if (point_truth.size() != cloud_S.size()) {
      return makeError("{}: frame {}: the cloud has no ground truth per point", frame.source,
                       frame.index);
    }
    if (labeling && !frame.color.empty()) {
      auto labels = labeling->networkLabels(frame.color);
      if (!labels) return makeError("frame {}: {}", frame.index, labels.error().message);
      for (std::size_t i = 0; i < labels->size(); ++i) {
        scores.network_pixels.add(frame.categories[i], score_as((*labels)[i]));
      }
    }
    if (predict) {
      cloud_S.categories.clear();
      if (Status s = predict(frame, cloud_S); !s) return s;
    }
    for (std::size_t i = 0; i < cloud_S.size(); ++i) {
      scores.points.add(point_truth[i], score_as(cloud_S.categories[i]));
    }
    truth.add(io::transformCloud(cloud_S, frame.T_W_S), point_truth);
    return {};
  };
  Progress progress("eval");
  const auto stats =
      orFail(pipeline::mapGeometry(*source, m, options, [&](std::size_t done, std::size_t total) {
        progress.update(done, total);
      }));
  scores.voxels = truth.score(m, score_as);
  scores.frames = stats.frames;
  return scores;
}

void runEvalLabels(const EvalArgs& args) {
  const pipeline::MapConfig config = effectiveConfig(args.config);
  pipeline::ScoreAs score_as;
  for (const auto& rule : args.score_as) orFail(score_as.parseRule(rule));

  pipeline::MapConfig::Perception perception = config.perception;
  perception.enabled = true;
  std::shared_ptr<PerceptionLabeling> labeling;
  if (!args.oracle) {
    labeling = orFail(PerceptionLabeling::create(perception, "sonomap eval labels"));
    if (!labeling) {
      fail(
          makeError("eval labels needs a segmentation model (sonomap models list; --model), or "
                    "--oracle"));
    }
  }
  const std::string labels_text =
      labeling ? labeling->description() : std::string("the ground truth (--oracle)");
  std::fprintf(stderr, "sonomap eval labels: labels from %s\n", labels_text.c_str());

  Scores total;
  for (const auto& dataset : args.datasets) {
    const Scores s = evaluateDataset(dataset, config, score_as, labeling.get());
    total.network_pixels.merge(s.network_pixels);
    total.points.merge(s.points);
    total.voxels.merge(s.voxels);
    total.frames += s.frames;
  }

  std::printf("\n%zu dataset(s), %zu frames, %.3f m voxels, labels from %s%s\n",
              args.datasets.size(), total.frames, config.map.resolution_m, labels_text.c_str(),
              score_as.describe().empty() ? "" : (", scored as " + score_as.describe()).c_str());
  if (labeling) printSummary("network on the color images (pixels)", total.network_pixels);
  printSummary("pipeline labels of the points", total.points);
  printSummary("map materials (voxels)", total.voxels);
  std::printf("\nvoxels (rows: ground truth, columns: map material):\n%s",
              total.voxels.table().c_str());
  nlohmann::json j = {
      {"datasets", args.datasets},
      {"frames", total.frames},
      {"resolution_m", config.map.resolution_m},
      {"labels", labels_text},
      {"score_as", score_as.describe()},
      {"points", toJson(total.points)},
      {"voxels", toJson(total.voxels)},
  };
  if (labeling) j["network_pixels"] = toJson(total.network_pixels);
  std::printf("%s\n", j.dump().c_str());
}

}  // namespace

void registerEvalCommands(CLI::App& app) {
  CLI::App* eval = app.add_subcommand("eval", "Measure label quality against ground truth");
  eval->require_subcommand(1);
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = eval->add_subcommand(
      "labels",
      "Map a dataset with ground-truth label images and report voxel accuracy, mean IoU, recall "
      "and the confusion matrix, beside the network's own pixel accuracy on the same frames");
  cmd->add_option("datasets", args->datasets,
                  "TUM RGB-D folders with labels.txt or labels/ (0-7, 255 unknown), or "
                  "synthetic:office[:N]; each is mapped on its own, the scores are summed")
      ->required();
  addMapConfigOptions(cmd, args->config);
  cmd->add_option("--score-as", args->score_as,
                  "Score a predicted category as another, e.g. door=wall (repeatable)");
  cmd->add_flag("--oracle", args->oracle,
                "Label the points with the ground truth itself: what the map alone loses");
  cmd->callback([args] { runEvalLabels(*args); });
}

}  // namespace sonomap::app
