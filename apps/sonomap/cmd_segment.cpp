// `sonomap segment <image>`: ADE20K CNN -> 8 acoustic categories (-> dense CRF), written as an
// 8-bit label PNG (value = category id, 255 unknown) and a colorized overlay with a legend.

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "command.hpp"
#include "sonomap/core/atomic_file.hpp"
#include "sonomap/core/category.hpp"
#include "sonomap/perception/category_segmentation.hpp"
#include "sonomap/perception/crf_refinement.hpp"
#include "sonomap/perception/label_image.hpp"
#include "sonomap/perception/label_mapping.hpp"
#include "sonomap/perception/model_manifest.hpp"
#include "sonomap/perception/segmenter.hpp"

namespace sonomap::app {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct SegmentArgs {
  std::string image;
  std::string model = perception::kDefaultModelName;
  std::vector<std::string> model_dirs;
  bool crf = false;
  bool lab = false;
  bool keep_unknown = false;
  int threads = 1;
  int crf_iterations = 5;
  float label_confidence = 0.8f;
  std::string output;
};

fs::path overlayPath(const fs::path& output) {
  fs::path p = output;
  p.replace_filename(output.stem().string() + "_overlay.png");
  return p;
}

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

void runSegment(const SegmentArgs& args) {
  if (args.threads < 1) fail(makeError("--threads {}: must be at least 1", args.threads));
  // CLI::Range lets NaN through (every comparison with it is false).
  if (!(args.label_confidence >= 0.0f && args.label_confidence <= 1.0f)) {
    fail(makeError("--label-confidence {}: must be in [0, 1]", args.label_confidence));
  }
  const fs::path output(args.output);
  // The labels are always PNG-encoded: another extension would name the file wrongly (and a
  // lossy format could not hold category ids anyway).
  std::string extension = output.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (extension != ".png") {
    fail(makeError("-o {}: the label image is written as PNG; use a .png file name, not {}",
                   args.output,
                   extension.empty() ? std::string("one without an extension")
                                     : "'" + output.extension().string() + "'"));
  }
  const fs::path overlay = overlayPath(output);
  std::error_code ec;
  const fs::path model_file = fs::exists(args.model, ec) ? fs::path(args.model) : fs::path();
  orFail(checkOutputsSpareInputs({{"<image>", args.image}, {"--model", model_file}},
                                 {{"-o", output}, {"the overlay of -o", overlay}}));
  // The input first: a missing or broken image is reported as such whether or not a model is
  // installed.
  orFail(checkRegularFileForReading(args.image));
  const Image<Rgb8> image = orFail(perception::readColorImage(args.image));
  std::vector<fs::path> dirs(args.model_dirs.begin(), args.model_dirs.end());
  dirs.push_back(userModelsDir());
  const perception::ModelInfo info = orFail(perception::resolveModel(args.model, dirs));
  const perception::LabelMapping mapping =
      orFail(perception::loadLabelMappingFor(info.manifest.label_set, info.manifest.num_classes));

  perception::OnnxSegmenterOptions seg_options;
  seg_options.num_threads = args.threads;
  auto segmenter = orFail(perception::createOnnxSegmenter(info, seg_options));
  perception::CategoryOptions category_options;
  category_options.label_confidence = args.label_confidence;

  auto start = Clock::now();
  perception::CategorySegmentation seg =
      orFail(perception::segmentCategories(*segmenter, image, mapping, category_options));
  const double cnn_ms = msSince(start);
  double crf_ms = 0.0;
  if (args.crf) {
    perception::CrfRefinementOptions crf;
    crf.crf.iterations = args.crf_iterations;
    crf.crf.pairwise =
        args.lab ? perception::CrfPairwise::kLabBell : perception::CrfPairwise::kRgbBilateral;
    crf.unknown =
        args.keep_unknown ? perception::UnknownPolicy::kKeep : perception::UnknownPolicy::kFill;
    start = Clock::now();
    seg = orFail(perception::refineWithDenseCrf(image, seg, crf));
    crf_ms = msSince(start);
  }

  orFail(perception::writeLabelPng(output, seg.labels));
  orFail(perception::writeColorPng(overlay, perception::renderCategoryOverlay(image, seg.labels)));

  std::array<std::size_t, kNumCategories + 1> counts{};
  for (std::size_t i = 0; i < seg.labels.size(); ++i) {
    ++counts[seg.labels[i] < kNumCategories ? seg.labels[i] : kNumCategories];
  }
  std::printf(
      "model %s (%s), %dx%d, CNN %.0f ms%s\n", info.manifest.name.c_str(),
      info.model_path.string().c_str(), image.width(), image.height(), cnn_ms,
      args.crf ? fmt::format(", CRF {} {:.0f} ms", args.lab ? "LAB" : "RGB", crf_ms).c_str() : "");
  for (int k = 0; k <= kNumCategories; ++k) {
    const std::size_t n = counts[static_cast<std::size_t>(k)];
    if (n == 0) continue;
    const std::uint8_t id = k < kNumCategories ? static_cast<std::uint8_t>(k) : kUnknownLabel;
    std::printf("  %3d %-12s %5.1f%%\n", id, std::string(categoryName(id)).c_str(),
                100.0 * static_cast<double>(n) / static_cast<double>(seg.labels.size()));
  }
  std::printf("wrote %s and %s\n", output.string().c_str(), overlay.string().c_str());
}

}  // namespace

void registerSegmentCommands(CLI::App& app) {
  auto args = std::make_shared<SegmentArgs>();
  CLI::App* cmd = app.add_subcommand("segment",
                                     "Label an image with the 8 acoustic categories (0 wall, 1 "
                                     "floor, 2 ceiling, 3 window, 4 door, "
                                     "5 furniture, 6 electronics, 7 chair, 255 unknown)");
  cmd->add_option("image", args->image, "Color image (JPEG, PNG, ...)")->required();
  cmd->add_option("-o,--output", args->output,
                  "Label PNG to write (8-bit, value = category id); the overlay goes to "
                  "<output>_overlay.png")
      ->required();
  cmd->add_option("--model", args->model,
                  "Model manifest name, manifest .json, or model file a manifest names; A+B "
                  "averages the class probabilities of two networks")
      ->capture_default_str();
  cmd->add_option("--models-dir", args->model_dirs,
                  "Extra folder to search for models (repeatable)");
  cmd->add_flag("--crf", args->crf, "Refine with the dense CRF (fills unknown pixels)");
  cmd->add_flag("--lab", args->lab,
                "CRF pairwise term in CIELAB (Bell et al. 2015) instead of RGB");
  cmd->add_flag("--keep-unknown", args->keep_unknown,
                "CRF keeps 'unknown' as a 9th label instead of filling it");
  cmd->add_option("--crf-iterations", args->crf_iterations, "Mean-field iterations")
      ->capture_default_str()
      ->check(CLI::Range(0, 100));
  cmd->add_option("--label-confidence", args->label_confidence,
                  "Probability given to the class of a label-map model (0..1)")
      ->capture_default_str()
      ->check(CLI::Range(0.0f, 1.0f));
  cmd->add_option("--threads", args->threads, "OpenCV DNN threads")->capture_default_str();
  cmd->callback([args] { runSegment(*args); });
}

}  // namespace sonomap::app
