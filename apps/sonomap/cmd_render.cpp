// `sonomap render <map.smap>`: software-rendered views of the 3-D color map and the 3-D material
// map with a material legend (paper Fig. 5 c-d); `sonomap render-frames <dataset>`: per frame,
// the projected image after hole filling and the segmentation before and after the dense CRF
// with a legend (paper Fig. 4, Fig. 5 a-b).

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "command.hpp"
#include "sonomap/core/category.hpp"
#include "sonomap/io/frame_source.hpp"
#include "sonomap/io/rgbd_to_cloud.hpp"
#include "sonomap/map/map_file.hpp"
#include "sonomap/map/voxel_map.hpp"
#include "sonomap/perception/category_segmentation.hpp"
#include "sonomap/perception/cloud_segmentation.hpp"
#include "sonomap/perception/crf_refinement.hpp"
#include "sonomap/perception/hole_filling.hpp"
#include "sonomap/perception/label_mapping.hpp"
#include "sonomap/perception/model_manifest.hpp"
#include "sonomap/perception/projection.hpp"
#include "sonomap/perception/segmenter.hpp"
#include "sonomap/render/annotate.hpp"
#include "sonomap/render/camera.hpp"
#include "sonomap/render/figures.hpp"
#include "sonomap/render/map_view.hpp"

namespace sonomap::app {
namespace {

namespace fs = std::filesystem;

/// Splits "a,b,c" (or "a:b" etc. with `sep`) into numbers; errors name the option.
Expected<std::vector<double>> parseNumbers(const std::string& option, const std::string& text,
                                           char sep) {
  std::vector<double> values;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, sep)) {
    try {
      std::size_t used = 0;
      const double v = std::stod(item, &used);
      if (used != item.size() || !std::isfinite(v)) throw std::invalid_argument(item);
      values.push_back(v);
    } catch (const std::exception&) {
      return makeError("{} '{}': '{}' is not a number", option, text, item);
    }
  }
  return values;
}

Expected<Eigen::Vector3d> parseVector(const std::string& option, const std::string& text) {
  auto v = parseNumbers(option, text, ',');
  if (!v) return v.error();
  if (v->size() != 3) return makeError("{} '{}': expected x,y,z", option, text);
  return Eigen::Vector3d((*v)[0], (*v)[1], (*v)[2]);
}

Expected<std::array<int, 2>> parseSize(const std::string& option, const std::string& text) {
  auto v = parseNumbers(option, text, 'x');
  if (!v || v->size() != 2 || (*v)[0] != std::floor((*v)[0]) || (*v)[1] != std::floor((*v)[1]) ||
      (*v)[0] < 1 || (*v)[1] < 1 || (*v)[0] > 16384 || (*v)[1] > 16384) {
    return makeError("{} '{}': expected WIDTHxHEIGHT in pixels (1..16384), e.g. 1280x960", option,
                     text);
  }
  return std::array<int, 2>{static_cast<int>((*v)[0]), static_cast<int>((*v)[1])};
}

Expected<std::vector<std::uint8_t>> parseCategories(const std::string& option,
                                                    const std::string& text) {
  std::vector<std::uint8_t> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    const auto id = categoryFromName(item);
    if (!id) return makeError("{} '{}': unknown category '{}'", option, text, item);
    out.push_back(*id);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// sonomap render

struct RenderArgs {
  std::string map_path;
  std::string output_dir;
  std::string mode = "both";
  std::string size = "1280x960";
  std::string view;  // az,el[,dist]
  std::string eye;
  std::string target;
  std::string up = "auto";
  double fov_deg = 45.0;
  bool keep_ceiling = false;
  std::string hide;  // extra categories
  double hide_above_m = std::nan("");
  bool no_shading = false;
  bool no_legend = false;
  std::string prefix = "map";
  const CLI::Option* hide_above_option = nullptr;  // given? (the default NaN means "off")
};

void runRender(const RenderArgs& args) {
  if (args.mode != "color" && args.mode != "material" && args.mode != "both") {
    fail(makeError("--mode '{}': expected color, material or both", args.mode));
  }
  const auto size = orFail(parseSize("--size", args.size));
  if (args.eye.empty() != args.target.empty()) {
    fail(makeError("--eye and --target go together (or use --view az,el[,dist])"));
  }
  if (!args.eye.empty() && !args.view.empty())
    fail(makeError("--view and --eye/--target exclude each other"));
  if (args.hide_above_option != nullptr && args.hide_above_option->count() > 0 &&
      !std::isfinite(args.hide_above_m)) {
    fail(makeError("--hide-above {}: must be a finite height (m)", args.hide_above_m));
  }
  // The images go into -o: a prefix with a folder part could write anywhere.
  if (args.prefix.find('/') != std::string::npos || args.prefix.find("..") != std::string::npos) {
    fail(
        makeError("--prefix '{}': must be a plain file-name prefix (no '/' or '..')", args.prefix));
  }
  const auto imagePath = [&](bool is_color) {
    return fs::path(args.output_dir) / (args.prefix + (is_color ? "_color.png" : "_material.png"));
  };
  std::vector<PathArgument> outputs;
  if (args.mode != "material") outputs.push_back({"the color image of -o", imagePath(true)});
  if (args.mode != "color") outputs.push_back({"the material image of -o", imagePath(false)});
  orFail(checkOutputsSpareInputs({{"<map>", args.map_path}}, outputs));
  const map::VoxelMap m = orFail(map::loadMap(args.map_path));
  if (!m.occupiedBounds())
    fail(makeError("{}: the map has no occupied voxels to render", args.map_path));

  render::MapFigureOptions figure;
  render::MapViewOptions& view = figure.view;
  std::string up_note;
  if (args.up == "auto") {
    if (const auto up = render::estimateUpAxis(m)) {
      view.up_W = *up;
      up_note = fmt::format("up ({:.2f}, {:.2f}, {:.2f}) from the floor plane", up->x(), up->y(),
                            up->z());
    } else {
      up_note = "up +z (no labelled floor or ceiling; --up to change)";
    }
  } else {
    view.up_W = orFail(parseVector("--up", args.up));
    up_note = "up from --up";
  }
  if (args.keep_ceiling) view.hide_categories.clear();
  for (const std::uint8_t c : orFail(parseCategories("--hide", args.hide)))
    view.hide_categories.push_back(c);
  view.hide_above_m = args.hide_above_m;
  view.shading = !args.no_shading;
  figure.legend = !args.no_legend;

  render::Camera camera;
  if (!args.eye.empty()) {
    camera.eye_W = orFail(parseVector("--eye", args.eye));
    camera.target_W = orFail(parseVector("--target", args.target));
    camera.up_W = view.up_W;
    camera.vertical_fov_deg = args.fov_deg;
    camera.width_px = size[0];
    camera.height_px = size[1];
    orFail(camera.validate());
  } else {
    render::OrbitView orbit;
    if (!args.view.empty()) {
      const auto v = orFail(parseNumbers("--view", args.view, ','));
      if (v.size() < 2 || v.size() > 3)
        fail(makeError("--view '{}': expected az,el[,dist]", args.view));
      orbit.azimuth_deg = v[0];
      orbit.elevation_deg = v[1];
      if (v.size() == 3) {
        if (!(v[2] > 0.0)) fail(makeError("--view '{}': distance must be > 0", args.view));
        orbit.distance_m = v[2];
      }
    }
    camera = orFail(render::defaultMapCamera(m, size[0], size[1], orbit, view, args.fov_deg));
  }

  std::error_code ec;
  fs::create_directories(args.output_dir, ec);
  if (ec) fail(makeError("{}: cannot create output directory: {}", args.output_dir, ec.message()));
  std::printf(
      "camera: eye (%.2f, %.2f, %.2f), target (%.2f, %.2f, %.2f), fov %.0f deg, %dx%d; %s\n",
      camera.eye_W.x(), camera.eye_W.y(), camera.eye_W.z(), camera.target_W.x(),
      camera.target_W.y(), camera.target_W.z(), camera.vertical_fov_deg, camera.width_px,
      camera.height_px, up_note.c_str());
  for (const auto mode : {render::MapColoring::kColor, render::MapColoring::kMaterial}) {
    const bool is_color = mode == render::MapColoring::kColor;
    if (args.mode != "both" && (args.mode == "color") != is_color) continue;
    view.mode = mode;
    // Timed render alone (the figure adds legend and caption).
    const auto timed = orFail(render::renderMapView(m, camera, view));
    const Image<Rgb8> image = orFail(render::renderMapFigure(m, camera, figure));
    const fs::path path = imagePath(is_color);
    orFail(render::writePng(image, path));
    std::printf("wrote %s: %zu voxels drawn (%zu hidden), %zu faces, %.0f ms\n",
                path.string().c_str(), timed.stats.drawn_voxels, timed.stats.hidden_voxels,
                timed.stats.faces, timed.stats.milliseconds);
  }
}

// ---------------------------------------------------------------------------------------------
// sonomap render-frames

struct RenderFramesArgs {
  std::string dataset;
  std::string output_dir;
  std::string frames = "0";
  std::string model;  // empty: default model if installed, else ground truth if the data has it
  std::vector<std::string> model_dirs;
  bool ground_truth = false;
  bool lab = false;
  int crf_iterations = 5;
  std::string size = "320x240";  // projection image size (as `sonomap map`); "sensor": native
  double max_depth_m = 0.0;      // not given: 4 m, 10 m for synthetic data
  const CLI::Option* max_depth_option = nullptr;
  int cnn_threads = 2;
};

/// A segmentation from ground-truth point categories: each pixel that shows a point gets
/// `confidence` on that point's category (rest spread evenly over the other planes); pixels
/// without a point (hole-filled or empty) are "unknown".
perception::CategorySegmentation groundTruthSegmentation(const perception::ProjectedImage& image,
                                                         const PointCloud& cloud,
                                                         float confidence) {
  perception::CategorySegmentation seg;
  seg.width_px = image.width();
  seg.height_px = image.height();
  const std::size_t n = static_cast<std::size_t>(seg.width_px) * seg.height_px;
  seg.probabilities.assign(n * perception::kNumCategoryPlanes,
                           (1.0f - confidence) / (perception::kNumCategoryPlanes - 1));
  for (std::size_t p = 0; p < n; ++p) {
    const std::int32_t point = image.point_of_pixel[p];
    int plane = perception::kUnknownPlane;
    if (point >= 0 && static_cast<std::size_t>(point) < cloud.categories.size() &&
        cloud.categories[static_cast<std::size_t>(point)] < kNumCategories) {
      plane = cloud.categories[static_cast<std::size_t>(point)];
    }
    seg.probabilities[static_cast<std::size_t>(plane) * n + p] = confidence;
  }
  seg.labels = Image<std::uint8_t>(seg.width_px, seg.height_px);
  seg.confidence = Image<float>(seg.width_px, seg.height_px);
  perception::updateLabelsFromProbabilities(seg);
  return seg;
}

void runRenderFrames(const RenderFramesArgs& args) {
  if (args.max_depth_option != nullptr && args.max_depth_option->count() > 0 &&
      !(std::isfinite(args.max_depth_m) && args.max_depth_m > 0.0)) {
    fail(makeError("--max-depth {}: must be a finite depth > 0 (m)", args.max_depth_m));
  }
  auto source = orFail(io::openDataset(args.dataset));
  std::vector<std::size_t> positions;
  for (const double v : orFail(parseNumbers("--frames", args.frames, ','))) {
    if (v < 0 || v != std::floor(v) || v >= static_cast<double>(source->size())) {
      fail(makeError("--frames '{}': {} is not a frame position in 0..{}", args.frames, v,
                     source->size() - 1));
    }
    positions.push_back(static_cast<std::size_t>(v));
  }
  if (positions.empty()) fail(makeError("--frames '{}': no frame given", args.frames));
  std::optional<std::array<int, 2>> size;
  if (args.size != "sensor") size = orFail(parseSize("--size", args.size));
  if (args.crf_iterations < 0) fail(makeError("--crf-iterations must be >= 0"));

  // The network, unless ground truth is asked for or the default model is missing.
  std::unique_ptr<perception::Segmenter> segmenter;
  perception::LabelMapping mapping;
  std::string labels_from = "ground-truth categories";
  if (!args.ground_truth) {
    std::vector<fs::path> dirs(args.model_dirs.begin(), args.model_dirs.end());
    dirs.push_back(userModelsDir());
    auto info = perception::resolveModel(
        args.model.empty() ? perception::kDefaultModelName : args.model, dirs);
    if (info) {
      mapping = orFail(
          perception::loadLabelMappingFor(info->manifest.label_set, info->manifest.num_classes));
      perception::OnnxSegmenterOptions seg_options;
      seg_options.num_threads = args.cnn_threads;
      segmenter = orFail(perception::createOnnxSegmenter(*info, seg_options));
      labels_from = "CNN " + info->manifest.name;
    } else if (!args.model.empty()) {
      fail(info.error());
    } else {
      std::fprintf(stderr,
                   "sonomap render-frames: default model not available (%s); using the dataset's "
                   "ground-truth categories\n",
                   info.error().message.c_str());
    }
  }

  std::error_code ec;
  fs::create_directories(args.output_dir, ec);
  if (ec) fail(makeError("{}: cannot create output directory: {}", args.output_dir, ec.message()));
  const bool synthetic = args.dataset.rfind("synthetic:", 0) == 0;

  for (const std::size_t position : positions) {
    const Frame frame = orFail(source->read(position));
    io::CloudOptions cloud_options;
    cloud_options.max_depth_m =
        args.max_depth_option != nullptr && args.max_depth_option->count() > 0
            ? args.max_depth_m
            : (synthetic ? 10.0 : 4.0);
    PointCloud cloud = orFail(io::depthToCloud(frame, cloud_options));
    perception::ProjectionOptions projection;
    if (size) {
      projection.width_px = (*size)[0];
      projection.height_px = (*size)[1];
    }
    perception::CrfRefinementOptions crf;
    crf.crf.iterations = args.crf_iterations;
    if (args.lab) crf.crf.pairwise = perception::CrfPairwise::kLabBell;

    perception::ProjectedImage image;
    perception::CategorySegmentation before;
    perception::CategorySegmentation after;
    int filled = 0;
    if (segmenter) {
      // Exactly the chain `sonomap map` runs per frame, keeping the pre-CRF segmentation.
      perception::CloudSegmentationOptions options;
      options.projection = projection;
      options.crf = crf;
      options.keep_before_crf = true;
      auto result =
          orFail(perception::segmentCloud(cloud, frame.intrinsics, *segmenter, mapping, options));
      image = std::move(result.image);
      if (result.before_crf) before = std::move(*result.before_crf);
      after = std::move(result.segmentation);
      filled = result.filled_pixels;
    } else {
      if (cloud.categories.empty()) {
        fail(
            makeError("{}: frame {} has no ground-truth categories and no model is available "
                      "(install one with `sonomap models fetch`, or pass --model)",
                      args.dataset, frame.index));
      }
      image = orFail(perception::projectCloud(cloud, frame.intrinsics, projection));
      filled = perception::fillHoles(image);
      before = groundTruthSegmentation(image, cloud, 0.8f);
      after = orFail(perception::refineWithDenseCrf(image.color, before, crf, &image.state));
    }

    render::FramePanelOptions panels;
    panels.title = fmt::format(
        "frame {} ({}x{}, {} hole pixels filled); labels: {}; dense CRF {}, {} iterations",
        frame.index, image.width(), image.height(), filled, labels_from,
        args.lab ? "CIELAB" : "RGB", args.crf_iterations);
    if (!segmenter) panels.before_label = "(b) ground truth of the projected points";
    const Image<Rgb8> figure = orFail(
        render::renderFramePanels(image, before.labels.empty() ? nullptr : &before, after, panels));
    const fs::path path = fs::path(args.output_dir) / fmt::format("frame_{:06d}.png", frame.index);
    orFail(render::writePng(figure, path));
    std::printf("wrote %s\n", path.string().c_str());
  }
}

}  // namespace

void registerRenderCommands(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand(
      "render", "Render a map (.smap) as PNG: 3-D color map and material map with a legend");
  cmd->add_option("map", args->map_path, "Map file (.smap)")->required();
  cmd->add_option("-o,--output", args->output_dir, "Output folder (created if needed)")->required();
  cmd->add_option("--mode", args->mode, "color, material or both")->capture_default_str();
  cmd->add_option("--size", args->size, "Image size WIDTHxHEIGHT")->capture_default_str();
  cmd->add_option("--view", args->view,
                  "Orbit view az,el[,dist] (degrees, metres) around the map's center; default "
                  "-60,55 at the distance that frames the map");
  cmd->add_option("--eye", args->eye, "Camera position x,y,z (with --target)");
  cmd->add_option("--target", args->target, "Point looked at x,y,z (with --eye)");
  cmd->add_option("--up", args->up,
                  "Up direction x,y,z, or auto: the normal of the labelled floor (else +z)")
      ->capture_default_str();
  cmd->add_option("--fov", args->fov_deg, "Vertical field of view (degrees)")
      ->capture_default_str();
  cmd->add_flag("--keep-ceiling", args->keep_ceiling,
                "Draw ceiling voxels too (hidden by default to see into the room)");
  cmd->add_option("--hide", args->hide, "More categories not to draw, e.g. furniture,chair");
  args->hide_above_option =
      cmd->add_option("--hide-above", args->hide_above_m,
                      "Do not draw voxels higher than this along the up direction (m)");
  cmd->add_flag("--no-shading", args->no_shading, "Flat colors (no Lambert shading)");
  cmd->add_flag("--no-legend", args->no_legend, "No material legend");
  cmd->add_option("--prefix", args->prefix,
                  "File name prefix: <prefix>_color.png, <prefix>_material.png")
      ->capture_default_str();
  cmd->callback([args] { runRender(*args); });

  auto fargs = std::make_shared<RenderFramesArgs>();
  CLI::App* fcmd = app.add_subcommand(
      "render-frames",
      "Per frame: projected image after hole filling, segmentation before and after the CRF (PNG)");
  fcmd->add_option("dataset", fargs->dataset,
                   "Dataset folder (7-Scenes or TUM RGB-D layout) or synthetic:office[:N]")
      ->required();
  fcmd->add_option("-o,--output", fargs->output_dir, "Output folder; writes frame_NNNNNN.png")
      ->required();
  fcmd->add_option("--frames", fargs->frames, "Frame positions, comma-separated, e.g. 0,50,100")
      ->capture_default_str();
  fcmd->add_option("--model", fargs->model,
                   "Segmentation model name or file (default: mosaic_r3_scores if installed, else "
                   "the dataset's ground truth)");
  fcmd->add_option("--models-dir", fargs->model_dirs, "Extra folder to search for models");
  fcmd->add_flag("--ground-truth", fargs->ground_truth,
                 "Use the dataset's ground-truth categories instead of a CNN (synthetic data)");
  fcmd->add_flag("--lab", fargs->lab, "CRF pairwise term in CIELAB instead of RGB");
  fcmd->add_option("--crf-iterations", fargs->crf_iterations, "Mean-field iterations")
      ->capture_default_str()
      ->check(CLI::Range(0, 100));
  fcmd->add_option("--size", fargs->size,
                   "Projected image size WIDTHxHEIGHT, or sensor (the camera's own size)")
      ->capture_default_str();
  fargs->max_depth_option =
      fcmd->add_option("--max-depth", fargs->max_depth_m,
                       "Drop depth above this (m; default 4, 10 for synthetic data)");
  fcmd->add_option("--cnn-threads", fargs->cnn_threads, "OpenCV DNN threads")
      ->capture_default_str();
  fcmd->callback([fargs] { runRenderFrames(*fargs); });
}

}  // namespace sonomap::app
