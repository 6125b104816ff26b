#include "map_config_flags.hpp"

#include <memory>

#include "command.hpp"

namespace sonomap::app {
namespace {

using pipeline::MapConfig;

// Adds `--name` bound to MapConfig's section.field: shown with the built-in default, applied
// over the config file only when given.
template <typename Section, typename T>
void option(CLI::App* cmd, ConfigFlags& args, const std::string& name, const std::string& help,
            Section MapConfig::*section, T Section::*field) {
  auto value = std::make_shared<T>(MapConfig{}.*section.*field);
  CLI::Option* opt = cmd->add_option(name, *value, help)->capture_default_str();
  if constexpr (requires { value->push_back(value->front()); }) opt->delimiter(',');
  args.overrides.push_back([opt, value, section, field](MapConfig& c) {
    if (opt->count() > 0) c.*section.*field = *value;
  });
}
// A topic or frame name of input.bag.
void bagOption(CLI::App* cmd, ConfigFlags& args, const std::string& name, const std::string& help,
               std::string io::BagOptions::*field) {
  auto value = std::make_shared<std::string>(MapConfig{}.input.bag.*field);
  CLI::Option* opt = cmd->add_option(name, *value, help)->capture_default_str();
  args.overrides.push_back([opt, value, field](MapConfig& c) {
    if (opt->count() > 0) c.input.bag.*field = *value;
  });
}
// A flag that sets a boolean config field to `to` when given.
template <typename Section>
void flag(CLI::App* cmd, ConfigFlags& args, const std::string& name, const std::string& help,
          bool Section::*field, Section MapConfig::*section, bool to) {
  CLI::Option* opt = cmd->add_flag(name, help);
  args.overrides.push_back([opt, section, field, to](MapConfig& c) {
    if (opt->count() > 0) c.*section.*field = to;
  });
}
// A string option parsed into an enum field by `parse` (validated by CLI11's IsMember first).
template <typename Section, typename E>
void choice(CLI::App* cmd, ConfigFlags& args, const std::string& name, const std::string& help,
            std::vector<std::string> choices, Section MapConfig::*section, E Section::*field,
            Expected<E> (*parse)(std::string_view), std::string_view (*show)(E)) {
  auto text = std::make_shared<std::string>(show(MapConfig{}.*section.*field));
  CLI::Option* opt = cmd->add_option(name, *text, help)
                         ->check(CLI::IsMember(std::move(choices)))
                         ->capture_default_str();
  args.overrides.push_back([opt, text, section, field, parse](MapConfig& c) {
    if (opt->count() > 0) c.*section.*field = *parse(*text);
  });
}

}  // namespace

MapConfig effectiveConfig(const ConfigFlags& flags, const MapConfig& base) {
  MapConfig config = base;
  if (!flags.config_path.empty()) config = orFail(pipeline::loadMapConfig(flags.config_path));
  for (const auto& apply : flags.overrides) apply(config);
  if (Status s = config.validate(); !s) fail(s.error());
  return config;
}

void addMapConfigOptions(CLI::App* cmd, ConfigFlags& a) {
  cmd->add_option("--config", a.config_path,
                  "YAML config (config/example.yaml lists every key); flags override it")
      ->check(CLI::ExistingFile);
  option(cmd, a, "--frames", "Frames A:B (A inclusive, B exclusive; either may be empty)",
         &MapConfig::input, &MapConfig::Input::frames);
  option(cmd, a, "--stride", "Keep every K-th pixel in x and y", &MapConfig::input,
         &MapConfig::Input::stride_px);
  option(cmd, a, "--min-depth", "Drop depth below this (m)", &MapConfig::input,
         &MapConfig::Input::min_depth_m);
  option(cmd, a, "--max-depth", "Drop depth above this (m)", &MapConfig::input,
         &MapConfig::Input::max_depth_m);
  bagOption(cmd, a, "--bag-depth-topic", "ROS bag: depth images (16UC1 mm or 32FC1 m)",
            &io::BagOptions::depth_topic);
  bagOption(cmd, a, "--bag-color-topic", "ROS bag: color images", &io::BagOptions::color_topic);
  bagOption(cmd, a, "--bag-camera-info-topic", "ROS bag: camera_info of the depth images",
            &io::BagOptions::camera_info_topic);
  bagOption(cmd, a, "--bag-world-frame",
            "ROS bag: TF frame of the poses (empty: the root of the sensor's TF tree)",
            &io::BagOptions::world_frame);
  bagOption(cmd, a, "--bag-sensor-frame",
            "ROS bag: TF frame of the depth images (empty: their header.frame_id)",
            &io::BagOptions::sensor_frame);
  option(cmd, a, "--resolution", "Voxel size (m)", &MapConfig::map, &MapConfig::Map::resolution_m);
  option(cmd, a, "--max-range", "Rays longer than this only clear space (m; <= 0: off)",
         &MapConfig::map, &MapConfig::Map::max_range_m);
  option(cmd, a, "--threads", "Ray-casting threads", &MapConfig::map, &MapConfig::Map::threads);
  choice(cmd, a, "--rays",
         "Free-space rays: octant (per endpoint voxel, the first ray into each of its 8 "
         "octants), exact (every point's ray, OctoMap's result voxel for voxel; slowest) or voxel "
         "(one ray per endpoint voxel to its centre, OctoMap's discretize mode; fastest)",
         {"octant", "exact", "voxel"}, &MapConfig::map, &MapConfig::Map::rays,
         &pipeline::parseRayMode, &pipeline::toString);
  {
    const std::string help = "Same as --rays exact";
    CLI::Option* exact = cmd->add_flag("--exact-rays", help);
    exact->excludes(cmd->get_option("--rays"));  // both given: which wins would be a guess
    a.overrides.push_back([exact](MapConfig& c) {
      if (exact->count() > 0) c.map.rays = pipeline::RayMode::kExact;
    });
  }
  option(cmd, a, "--max-memory", "Stop with an error when the map exceeds this (MiB; 0: off)",
         &MapConfig::map, &MapConfig::Map::max_memory_mib);
  option(cmd, a, "--model",
         "Segmentation model name or file (default: mosaic_r3_s4_scores; see `sonomap models "
         "list`); A+B averages the class probabilities of two networks",
         &MapConfig::perception, &MapConfig::Perception::model);
  flag(cmd, a, "--no-labels", "Map geometry and color only (no segmentation)",
       &MapConfig::Perception::enabled, &MapConfig::perception, false);
  choice(cmd, a, "--label-source",
         "Image the network segments for RGB-D frames: color (the sensor's registered color "
         "image) or projection (the image rebuilt from the cloud, paper eq. 1; always used for "
         "unorganized clouds)",
         {"color", "projection"}, &MapConfig::perception, &MapConfig::Perception::label_source,
         &pipeline::parseLabelSource, &pipeline::toString);
  flag(cmd, a, "--geometric-prior",
       "Ceilings/floors horizontal, walls/windows/doors vertical, from the depth normals (a "
       "level camera)",
       &MapConfig::Perception::geometric_prior, &MapConfig::perception, true);
  flag(cmd, a, "--no-geometric-prior", "Labels from the network alone (no geometric prior)",
       &MapConfig::Perception::geometric_prior, &MapConfig::perception, false);
  choice(cmd, a, "--fusion",
         "How labels enter the voxel histograms: count (one vote per point) or confidence "
         "(weighted by the network's confidence)",
         {"count", "confidence"}, &MapConfig::perception, &MapConfig::Perception::fusion,
         &pipeline::parseLabelFusion, &pipeline::toString);
  flag(cmd, a, "--no-crf", "Skip the dense CRF after the CNN", &MapConfig::Perception::crf,
       &MapConfig::perception, false);
  flag(cmd, a, "--crf", "Run the dense CRF after the CNN", &MapConfig::Perception::crf,
       &MapConfig::perception, true);
  choice(cmd, a, "--crf-mode",
         "CRF pairwise term: rgb (Kraehenbuehl & Koltun) or lab (CIELAB, Bell et al. 2015)",
         {"rgb", "lab"}, &MapConfig::perception, &MapConfig::Perception::crf_mode,
         &pipeline::parseCrfMode, &pipeline::toString);
  {
    const std::string help = "Same as --crf-mode lab";
    CLI::Option* lab = cmd->add_flag("--lab", help);
    a.overrides.push_back([lab](MapConfig& c) {
      if (lab->count() > 0) c.perception.crf_mode = pipeline::CrfMode::kLab;
    });
  }
  option(cmd, a, "--crf-position-weight",
         "Weight of the CRF's 3-D position kernel (point behind each pixel; 0: off)",
         &MapConfig::perception, &MapConfig::Perception::crf_position_weight);
  option(cmd, a, "--cnn-threads", "OpenCV DNN threads", &MapConfig::perception,
         &MapConfig::Perception::cnn_threads);
  option(cmd, a, "--image-width", "Width of the segmented image (CRF and labels)",
         &MapConfig::perception, &MapConfig::Perception::image_width_px);
  option(cmd, a, "--image-height", "Height of that image", &MapConfig::perception,
         &MapConfig::Perception::image_height_px);
  flag(cmd, a, "--realtime",
       "Real-time mode: geometry of every frame at the sensor rate, keyframes segmented in a "
       "worker",
       &MapConfig::Realtime::enabled, &MapConfig::realtime, true);
  option(cmd, a, "--rate", "Real-time: sensor frame rate (Hz; 0: as fast as possible)",
         &MapConfig::realtime, &MapConfig::Realtime::sensor_rate_hz);
  option(cmd, a, "--keyframe-interval", "Real-time: a keyframe at least every N frames",
         &MapConfig::realtime, &MapConfig::Realtime::keyframe_interval);
  choice(cmd, a, "--mesh", "Surface mesh format", {"none", "glb", "gltf", "obj"},
         &MapConfig::output, &MapConfig::Output::mesh, &pipeline::parseMeshFormat,
         &pipeline::toString);
  option(cmd, a, "--render-frames", "Write figures (image, CNN, CRF) for these frame indices",
         &MapConfig::output, &MapConfig::Output::render_frames);
  flag(cmd, a, "--no-renders", "Skip the map renders (PNG)", &MapConfig::Output::render_map,
       &MapConfig::output, false);
  option(cmd, a, "--checkpoint-every", "Write a checkpoint every N frames (0: never)",
         &MapConfig::checkpoint, &MapConfig::Checkpoint::every_frames);
}

}  // namespace sonomap::app
