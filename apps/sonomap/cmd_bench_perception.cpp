// `sonomap bench perception`: milliseconds per perception stage on a real 7-Scenes frame:
// projection, hole filling, each CNN at 1 and 2 threads, category mapping, and the dense CRF at
// 320x240 and 640x480 (9 labels, 5 iterations, RGB and LAB). Last line: one JSON object.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "sonomap/io/rgbd_to_cloud.hpp"
#include "sonomap/io/seven_scenes.hpp"
#include "sonomap/perception/category_segmentation.hpp"
#include "sonomap/perception/crf_refinement.hpp"
#include "sonomap/perception/hole_filling.hpp"
#include "sonomap/perception/label_mapping.hpp"
#include "sonomap/perception/model_manifest.hpp"
#include "sonomap/perception/projection.hpp"
#include "sonomap/perception/segmenter.hpp"

namespace sonomap::app {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct BenchArgs {
  std::string dataset;
  std::size_t frame = 0;
  int repetitions = 5;
  std::vector<std::string> models;  ///< empty: every model whose file is available
  std::vector<int> threads = {1, 2};
  std::vector<std::string> model_dirs;
};

struct Stats {
  double min_ms = 0.0;
  double median_ms = 0.0;
  double max_ms = 0.0;
};

/// One untimed warm-up run (first inference allocates, caches fill), then `repetitions` timed;
/// `setup` runs untimed before each run.
Stats timeIt(
    int repetitions, const std::function<void()>& run, const std::function<void()>& setup = [] {}) {
  setup();
  run();
  std::vector<double> ms;
  for (int i = 0; i < repetitions; ++i) {
    setup();
    const auto start = Clock::now();
    run();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
  }
  std::sort(ms.begin(), ms.end());
  const std::size_t n = ms.size();
  const double median = n % 2 == 1 ? ms[n / 2] : 0.5 * (ms[n / 2 - 1] + ms[n / 2]);
  return {ms.front(), median, ms.back()};
}

Image<Rgb8> downscale2(const Image<Rgb8>& image) {
  Image<Rgb8> out(image.width() / 2, image.height() / 2);
  for (int y = 0; y < out.height(); ++y) {
    for (int x = 0; x < out.width(); ++x) {
      int r = 0, g = 0, b = 0;
      for (int d = 0; d < 4; ++d) {
        const Rgb8 c = image(2 * x + d % 2, 2 * y + d / 2);
        r += c.r;
        g += c.g;
        b += c.b;
      }
      out(x, y) = {static_cast<std::uint8_t>(r / 4), static_cast<std::uint8_t>(g / 4),
                   static_cast<std::uint8_t>(b / 4)};
    }
  }
  return out;
}

void runBench(const BenchArgs& args) {
  if (args.repetitions < 1)
    fail(makeError("--repetitions {}: must be at least 1", args.repetitions));
  const fs::path dataset = args.dataset.empty()
                               ? perception::dataDir().parent_path().parent_path() / "shared" /
                                     "data" / "7scenes-redkitchen"
                               : fs::path(args.dataset);
  auto source = orFail(io::SevenScenesSource::open(dataset));
  if (args.frame >= source->size()) {
    fail(makeError("--frame {}: {} has {} frames", args.frame, dataset.string(), source->size()));
  }
  const Frame frame = orFail(source->read(args.frame));
  const PointCloud cloud_S = orFail(io::depthToCloud(frame));

  nlohmann::json result;
  result["benchmark"] = "perception";
  result["frame"] = frame.source;
  result["points"] = cloud_S.size();
  result["repetitions"] = args.repetitions;
  nlohmann::json stages = nlohmann::json::array();
  auto report = [&](const std::string& stage, const Stats& s, nlohmann::json extra = {}) {
    std::printf("%-44s median %8.2f ms  min %8.2f  max %8.2f\n", stage.c_str(), s.median_ms,
                s.min_ms, s.max_ms);
    std::fflush(stdout);
    nlohmann::json j = {
        {"stage", stage}, {"median_ms", s.median_ms}, {"min_ms", s.min_ms}, {"max_ms", s.max_ms}};
    if (extra.is_object()) j.update(extra);
    stages.push_back(std::move(j));
  };
  std::printf("frame %s: %zu points, %dx%d\n", frame.source.c_str(), cloud_S.size(),
              frame.intrinsics.width_px, frame.intrinsics.height_px);

  perception::ProjectedImage projected;
  report("projection 640x480", timeIt(args.repetitions, [&] {
           projected = orFail(perception::projectCloud(cloud_S, frame.intrinsics));
         }));
  perception::ProjectedImage filled;
  int filled_pixels = 0;
  const Stats fill_stats = timeIt(
      args.repetitions, [&] { filled_pixels = perception::fillHoles(filled); },
      [&] { filled = projected; });
  report("hole filling (radius 8)", fill_stats, {{"filled_pixels", filled_pixels}});

  std::vector<fs::path> dirs(args.model_dirs.begin(), args.model_dirs.end());
  dirs.push_back(userModelsDir());
  std::vector<perception::ModelInfo> models;
  if (args.models.empty()) {
    for (auto& m : perception::findModels(dirs)) {
      if (m.available()) models.push_back(std::move(m));
    }
  } else {
    for (const auto& name : args.models)
      models.push_back(orFail(perception::resolveModel(name, dirs)));
  }

  perception::CategorySegmentation for_crf;
  for (const auto& info : models) {
    const perception::LabelMapping mapping =
        orFail(perception::loadLabelMappingFor(info.manifest.label_set, info.manifest.num_classes));
    perception::ClassOutput output;
    for (const int threads : args.threads) {
      perception::OnnxSegmenterOptions options;
      options.num_threads = threads;
      auto segmenter = orFail(perception::createOnnxSegmenter(info, options));
      report(
          fmt::format("cnn {} ({} thread{})", info.manifest.name, threads, threads == 1 ? "" : "s"),
          timeIt(args.repetitions, [&] { output = orFail(segmenter->segment(filled.color)); }),
          {{"model", info.manifest.name}, {"threads", threads}});
    }
    perception::CategorySegmentation seg;
    report(fmt::format("categories {}", info.manifest.name),
           timeIt(args.repetitions,
                  [&] {
                    seg = orFail(perception::categoriesFromOutput(output, mapping,
                                                                  info.manifest.softmax_temperature,
                                                                  filled.width(), filled.height()));
                  }),
           {{"model", info.manifest.name}});
    if (info.manifest.name == perception::kDefaultModelName || for_crf.probabilities.empty()) {
      for_crf = std::move(seg);
    }
  }

  if (!for_crf.probabilities.empty()) {
    // 320x240: the image halved and the probabilities resized from the full-size planes.
    const Image<Rgb8> small_image = downscale2(filled.color);
    const perception::CategorySegmentation small_seg = perception::resizeToImage(
        for_crf, for_crf.width_px, for_crf.height_px, small_image.width(), small_image.height());
    for (const auto pairwise :
         {perception::CrfPairwise::kRgbBilateral, perception::CrfPairwise::kLabBell}) {
      perception::CrfRefinementOptions crf;
      crf.crf.iterations = 5;
      crf.crf.pairwise = pairwise;
      crf.unknown = perception::UnknownPolicy::kKeep;  // 9 labels
      const char* mode = pairwise == perception::CrfPairwise::kLabBell ? "lab" : "rgb";
      for (const bool full : {false, true}) {
        const Image<Rgb8>& image = full ? filled.color : small_image;
        const perception::CategorySegmentation& seg = full ? for_crf : small_seg;
        report(
            fmt::format("crf {} {}x{} 9 labels 5 iterations", mode, image.width(), image.height()),
            timeIt(args.repetitions,
                   [&] { (void)orFail(perception::refineWithDenseCrf(image, seg, crf)); }),
            {{"pairwise", mode},
             {"width", image.width()},
             {"height", image.height()},
             {"labels", 9},
             {"iterations", 5}});
      }
    }
  }
  result["stages"] = std::move(stages);
  std::printf("%s\n", result.dump().c_str());
}

}  // namespace

void registerPerceptionBench(CLI::App& bench) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* cmd = bench.add_subcommand(
      "perception", "ms per perception stage on a 7-Scenes frame (median/min/max; last line JSON)");
  cmd->add_option("--dataset", args->dataset,
                  "7-Scenes folder (default ../shared/data/7scenes-redkitchen)");
  cmd->add_option("--frame", args->frame, "Frame position in the folder")->capture_default_str();
  cmd->add_option("--repetitions", args->repetitions, "Timed runs per stage (after one warm-up)")
      ->capture_default_str();
  cmd->add_option("--model", args->models, "Model to time (repeatable; default: every available)");
  cmd->add_option("--threads", args->threads, "OpenCV DNN thread counts to time")
      ->capture_default_str();
  cmd->add_option("--models-dir", args->model_dirs, "Extra folder to search for models");
  cmd->callback([args] { runBench(*args); });
}

}  // namespace sonomap::app
