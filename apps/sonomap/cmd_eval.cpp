// `sonomap eval labels <dataset>`: maps a dataset with per-frame ground-truth label images and
// scores the labels against them: the network's own 2-D pixel accuracy on the color images (the
// ceiling), the accuracy of the points' labels, and the voxel accuracy of the map's materials.

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "map_config_flags.hpp"
#include "map_run.hpp"
#include "progress.hpp"
#include "sonomap/core/atomic_file.hpp"
#include "sonomap/io/frame_source.hpp"
#include "sonomap/io/rgbd_to_cloud.hpp"
#include "sonomap/io/tum_rgbd.hpp"
#include "sonomap/map/map_file.hpp"
#include "sonomap/pipeline/label_evaluation.hpp"

namespace sonomap::app {
namespace {

using pipeline::ConfusionMatrix;

struct EvalArgs {
  std::vector<std::string> datasets;
  ConfigFlags config;
  std::vector<std::string> score_as;
  bool oracle = false;
  std::string corrupt_path;  ///< eval JSON whose points confusion matrix corrupts the truth
  int corrupt_block_px = 32;
  std::uint64_t seed = 1;
};

/// Simulated network errors for fusion experiments: the ground truth of each block x block pixel
/// tile of a frame is replaced, per category, by a label drawn from that category's row of a
/// measured confusion matrix, so errors are spatially correlated like a real network's. The
/// label's confidence is the measured precision of the drawn category (a calibrated network's
/// confidence on average).
class ConfusionNoise {
 public:
  static Expected<ConfusionNoise> load(const std::string& path, int block_px, std::uint64_t seed) {
    if (Status s = checkRegularFileForReading(path); !s) return s.error();  // not /dev/zero
    std::ifstream in(path);
    if (!in) return makeError("{}: cannot open the file", path);
    // The eval prints its JSON as the last line: take the last non-empty line.
    std::string line, last;
    while (std::getline(in, line)) {
      if (!line.empty()) last = line;
    }
    nlohmann::json j = nlohmann::json::parse(last, nullptr, false);
    if (j.is_discarded() || !j.contains("points") || !j["points"].contains("confusion")) {
      return makeError("{}: not a `sonomap eval labels` JSON line (no points.confusion)", path);
    }
    ConfusionNoise noise;
    noise.block_px_ = std::max(block_px, 1);
    noise.seed_ = seed;
    const auto& rows = j["points"]["confusion"];
    if (!rows.is_array() || rows.size() != kNumCategories) {
      return makeError("{}: points.confusion must have {} rows", path, kNumCategories);
    }
    std::array<double, ConfusionMatrix::kPredictions> column{};
    for (int t = 0; t < kNumCategories; ++t) {
      const auto& row = rows[static_cast<std::size_t>(t)];
      if (!row.is_array() || row.size() != ConfusionMatrix::kPredictions) {
        return makeError("{}: points.confusion row {} must have {} numbers", path, t,
                         ConfusionMatrix::kPredictions);
      }
      double sum = 0.0;
      for (int p = 0; p < ConfusionMatrix::kPredictions; ++p) {
        if (!row[static_cast<std::size_t>(p)].is_number()) {
          return makeError("{}: points.confusion row {} holds a non-number", path, t);
        }
        const double v = row[static_cast<std::size_t>(p)].get<double>();
        sum += v;
        noise.cdf_[t][p] = sum;
        column[p] += v;
      }
      // A category the matrix never saw stays itself.
      for (int p = 0; p < ConfusionMatrix::kPredictions; ++p) {
        noise.cdf_[t][p] = sum > 0.0 ? noise.cdf_[t][p] / sum : (p >= t ? 1.0 : 0.0);
      }
    }
    for (int p = 0; p < kNumCategories; ++p) {
      const double tp =
          rows[static_cast<std::size_t>(p)][static_cast<std::size_t>(p)].get<double>();
      noise.precision_[p] = column[p] > 0.0 ? tp / column[p] : 0.0;
    }
    return noise;
  }

  /// Replaces cloud_S.categories (the truth) by simulated predictions and sets label_weights.
  void apply(const Frame& frame, PointCloud& cloud_S) const {
    const int width = frame.depth_m.width();
    cloud_S.label_weights.assign(cloud_S.size(), 1);
    for (std::size_t i = 0; i < cloud_S.size(); ++i) {
      const std::uint8_t truth = cloud_S.categories[i];
      if (truth >= kNumCategories || width <= 0) continue;
      const std::uint32_t pixel = cloud_S.pixel_index[i];
      const std::uint64_t bx = (pixel % static_cast<std::uint32_t>(width)) / block_px_;
      const std::uint64_t by = (pixel / static_cast<std::uint32_t>(width)) / block_px_;
      // splitmix64 of (seed, frame, block, category): one draw per tile and category.
      std::uint64_t z = seed_ ^ (frame.index * 0x9E3779B97F4A7C15ULL) ^ (bx << 20) ^ (by << 40) ^
                        (static_cast<std::uint64_t>(truth) << 60);
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
      z ^= z >> 31;
      const double u = static_cast<double>(z >> 11) * 0x1.0p-53;
      int p = 0;
      while (p < ConfusionMatrix::kPredictions - 1 && u >= cdf_[truth][p]) ++p;
      cloud_S.categories[i] = p < kNumCategories ? static_cast<std::uint8_t>(p) : kUnknownLabel;
      const double confidence = p < kNumCategories ? precision_[p] : 0.0;
      cloud_S.label_weights[i] = static_cast<std::uint8_t>(1 + std::lround(15.0 * confidence));
    }
  }

 private:
  ConfusionNoise() = default;
  int block_px_ = 32;
  std::uint64_t seed_ = 1;
  std::array<std::array<double, ConfusionMatrix::kPredictions>, kNumCategories> cdf_{};
  std::array<double, kNumCategories> precision_{};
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
                       const pipeline::ScoreAs& score_as, PerceptionLabeling* labeling,
                       const ConfusionNoise* noise) {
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
  options.integration.ray_subsampling = pipeline::raySubsamplingOf(config.map.rays);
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
    } else if (noise != nullptr) {
      noise->apply(frame, cloud_S);
      if (config.perception.fusion == pipeline::LabelFusion::kCount) cloud_S.label_weights.clear();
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
  std::optional<ConfusionNoise> noise;
  if (!args.corrupt_path.empty()) {
    noise = orFail(ConfusionNoise::load(args.corrupt_path, args.corrupt_block_px, args.seed));
  }
  std::shared_ptr<PerceptionLabeling> labeling;
  if (!args.oracle && !noise) {
    labeling = orFail(createLabeling(perception, "sonomap eval labels"));
    if (!labeling) {
      fail(
          makeError("eval labels needs a segmentation model (sonomap models list; --model), or "
                    "--oracle"));
    }
  }
  std::string labels_text =
      labeling ? labeling->description() : std::string("the ground truth (--oracle)");
  if (noise) {
    labels_text = fmt::format(
        "the ground truth corrupted by the confusion matrix of {} ({} px tiles, seed {}), {} "
        "fusion",
        args.corrupt_path, args.corrupt_block_px, args.seed,
        pipeline::toString(config.perception.fusion));
  }
  std::fprintf(stderr, "sonomap eval labels: labels from %s\n", labels_text.c_str());

  Scores total;
  for (const auto& dataset : args.datasets) {
    const Scores s =
        evaluateDataset(dataset, config, score_as, labeling.get(), noise ? &*noise : nullptr);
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

void runEvalStability(const std::string& before_path, const std::string& after_path) {
  const map::VoxelMap before = orFail(map::loadMap(before_path));
  const map::VoxelMap after = orFail(map::loadMap(after_path));
  const pipeline::MaterialChange c = orFail(pipeline::compareMaterials(before, after));
  std::printf(
      "%zu voxels occupied with a material in both maps: %zu changed material (%.2f %%); %zu only "
      "in %s, %zu only in %s\n",
      c.compared, c.changed, 100.0 * c.changedFraction(), c.only_before, before_path.c_str(),
      c.only_after, after_path.c_str());
  const nlohmann::json j = {{"before", before_path},
                            {"after", after_path},
                            {"compared", c.compared},
                            {"changed", c.changed},
                            {"changed_fraction", c.changedFraction()},
                            {"only_before", c.only_before},
                            {"only_after", c.only_after}};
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
  cmd->add_option("--corrupt", args->corrupt_path,
                  "Instead of a network, corrupt the ground truth with the points confusion matrix "
                  "of this `eval labels` JSON (its last line), tile by tile (fusion experiments)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--corrupt-tile", args->corrupt_block_px,
                  "Tile size of --corrupt in pixels: one draw per tile and category")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "Random seed of --corrupt")->capture_default_str();
  cmd->callback([args] { runEvalLabels(*args); });

  auto paths = std::make_shared<std::pair<std::string, std::string>>();
  CLI::App* stability = eval->add_subcommand(
      "stability",
      "Compare the materials of two maps of one run (e.g. after frame 150 and after frame 300): "
      "the fraction of voxels whose material changed");
  stability->add_option("before", paths->first, "Earlier map (.smap)")->required();
  stability->add_option("after", paths->second, "Later map (.smap)")->required();
  stability->callback([paths] { runEvalStability(paths->first, paths->second); });
}

}  // namespace sonomap::app
