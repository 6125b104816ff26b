#include "sonomap/pipeline/map_options.hpp"

#include <cmath>
#include <initializer_list>
#include <type_traits>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

namespace sonomap::pipeline {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The field `member` of MapConfig as an OptionField (a captureless lambda's function pointer).
#define SONOMAP_FIELD(member)   \
  +[](MapConfig & c) -> auto& { \
    return c.member;            \
  }

template <typename E>
ChoiceField choice(E& (*field)(MapConfig&), std::initializer_list<E> values,
                   Expected<E> (*parse)(std::string_view)) {
  ChoiceField f;
  for (const E v : values) f.names.emplace_back(toString(v));
  // Reading does not modify the config; the field accessor just has one signature.
  f.get = [field](const MapConfig& c) { return toString(field(const_cast<MapConfig&>(c))); };
  f.set = [field, parse](MapConfig& c, std::string_view text) -> Status {
    auto value = parse(text);
    if (!value) return value.error();
    field(c) = *value;
    return {};
  };
  return f;
}

OptionRange atLeast(double min, std::string_view note = {}) { return {.min = min, .note = note}; }
OptionRange above(double min) { return {.min = min, .min_exclusive = true}; }
OptionRange within(double min, double max, std::string_view note = {}) {
  return {.min = min, .max = max, .note = note};
}
OptionRange aboveUpTo(double min, double max) {
  return {.min = min, .max = max, .min_exclusive = true};
}
OptionRange anyFinite(std::string_view note = {}) { return {.note = note}; }

std::vector<MapOption> buildTable() {
  using E = std::vector<MapOption>;
  return E{
      // input
      {"input", "frames", "Frames A:B to map, A inclusive, B exclusive; either side may be empty",
       SONOMAP_FIELD(input.frames), "--frames"},
      {"input", "stride_px", "Keep every K-th pixel in x and y", SONOMAP_FIELD(input.stride_px),
       "--stride", "", atLeast(1)},
      {"input", "min_depth_m", "Depth below this is dropped (m)", SONOMAP_FIELD(input.min_depth_m),
       "--min-depth", "", atLeast(0)},
      {"input", "max_depth_m", "Depth above this is dropped (m); must exceed min_depth_m",
       SONOMAP_FIELD(input.max_depth_m), "--max-depth", "", above(0)},
      {"input", "bag_depth_topic",
       "ROS bag: topic of the depth images (sensor_msgs/Image, 16UC1 in mm or 32FC1 in m)",
       SONOMAP_FIELD(input.bag.depth_topic), "--bag-depth-topic"},
      {"input", "bag_color_topic",
       "ROS bag: topic of the color images (rgb8, bgr8, rgba8, bgra8 or mono8)",
       SONOMAP_FIELD(input.bag.color_topic), "--bag-color-topic"},
      {"input", "bag_camera_info_topic",
       "ROS bag: topic of the depth images' sensor_msgs/CameraInfo (their K)",
       SONOMAP_FIELD(input.bag.camera_info_topic), "--bag-camera-info-topic"},
      {"input", "bag_world_frame",
       "ROS bag: TF frame of the poses; empty: the root of the sensor frame's TF tree",
       SONOMAP_FIELD(input.bag.world_frame), "--bag-world-frame"},
      {"input", "bag_sensor_frame",
       "ROS bag: TF frame of the depth images; empty: their header.frame_id",
       SONOMAP_FIELD(input.bag.sensor_frame), "--bag-sensor-frame"},
      // map
      {"map", "resolution_m", "Voxel edge length (m)", SONOMAP_FIELD(map.resolution_m),
       "--resolution", "", within(1e-3, 10.0)},
      {"map", "max_range_m", "Rays longer than this only clear space (m)",
       SONOMAP_FIELD(map.max_range_m), "--max-range", "", anyFinite("<= 0: off")},
      {"map", "threads", "Ray-casting threads", SONOMAP_FIELD(map.threads), "--threads", "",
       within(1, 256)},
      {"map", "rays",
       "Free-space rays: octant (per endpoint voxel, the first ray into each of its 8 octants), "
       "exact (every point's ray: OctoMap's result voxel for voxel; slowest) or voxel (one ray "
       "per endpoint voxel to its centre: OctoMap's discretize mode; fastest). `exact_rays: "
       "true` in older configs reads as `rays: exact`",
       choice(SONOMAP_FIELD(map.rays), {RayMode::kOctant, RayMode::kExact, RayMode::kVoxel},
              &parseRayMode),
       "--rays"},
      {"map", "max_memory_mib", "Stop with an error when the map grows beyond this (MiB)",
       SONOMAP_FIELD(map.max_memory_mib), "--max-memory", "", atLeast(0, "0: no limit")},
      {"map", "extent_m",
       "World-frame box [min_x, min_y, min_z, max_x, max_y, max_z] (m): a point outside stops "
       "the run; []: no limit",
       SONOMAP_FIELD(map.extent_m)},
      // perception
      {"perception", "enabled",
       "Segment the frames and map materials (false: geometry and color "
       "only)",
       SONOMAP_FIELD(perception.enabled), "", "--no-labels"},
      {"perception", "model",
       "Segmentation network: a name (sonomap models list) or an .onnx/.json path; A+B averages "
       "the class probabilities of two networks; empty: the default, mosaic_r3_s4_scores",
       SONOMAP_FIELD(perception.model), "--model"},
      {"perception", "cnn_threads", "OpenCV DNN threads", SONOMAP_FIELD(perception.cnn_threads),
       "--cnn-threads", "", within(1, 256)},
      {"perception", "label_source",
       "Image the network segments for RGB-D frames: color (the sensor's registered color image) "
       "or projection (the image rebuilt from the cloud, paper eq. 1; always used for clouds "
       "without an image)",
       choice(SONOMAP_FIELD(perception.label_source),
              {LabelSource::kColor, LabelSource::kProjection}, &parseLabelSource),
       "--label-source"},
      {"perception", "image_width_px", "Width of the segmented image: the labels and the CRF (px)",
       SONOMAP_FIELD(perception.image_width_px), "--image-width", "", within(16, 8192)},
      {"perception", "image_height_px", "Height of the segmented image (px)",
       SONOMAP_FIELD(perception.image_height_px), "--image-height", "", within(16, 8192)},
      {"perception", "geometric_prior",
       "Ceilings and floors horizontal, walls, windows and doors vertical, from the depth "
       "normals (a level camera)",
       SONOMAP_FIELD(perception.geometric_prior), "--geometric-prior", "--no-geometric-prior"},
      {"perception", "fusion",
       "How labels enter the voxel histograms: count (one vote per point) or confidence (a "
       "weight of 1 + 15 x the network's confidence)",
       choice(SONOMAP_FIELD(perception.fusion), {LabelFusion::kCount, LabelFusion::kConfidence},
              &parseLabelFusion),
       "--fusion"},
      {"perception", "crf", "Dense CRF after the CNN", SONOMAP_FIELD(perception.crf), "--crf",
       "--no-crf"},
      {"perception", "crf_mode",
       "CRF pairwise term: rgb (Kraehenbuehl & Koltun) or lab (CIELAB, Bell et al. 2015)",
       choice(SONOMAP_FIELD(perception.crf_mode), {CrfMode::kRgb, CrfMode::kLab}, &parseCrfMode),
       "--crf-mode"},
      {"perception", "crf_iterations", "Mean-field iterations of the CRF",
       SONOMAP_FIELD(perception.crf_iterations), "", "", within(0, 100)},
      {"perception", "crf_gaussian_weight",
       "Potts weight of the CRF's smoothness kernel (densecrf's default: 3)",
       SONOMAP_FIELD(perception.crf_gaussian_weight), "", "", within(0, 1e3, "0: off")},
      {"perception", "crf_bilateral_weight",
       "Potts weight of the CRF's appearance (color) kernel (densecrf's default: 10)",
       SONOMAP_FIELD(perception.crf_bilateral_weight), "", "", within(0, 1e3, "0: off")},
      {"perception", "crf_bilateral_sxy_px", "Position std dev of the appearance kernel (px)",
       SONOMAP_FIELD(perception.crf_bilateral_sxy_px), "", "", aboveUpTo(0, 1e4)},
      {"perception", "crf_bilateral_srgb", "Color std dev of the appearance kernel",
       SONOMAP_FIELD(perception.crf_bilateral_srgb), "", "", aboveUpTo(0, 1e3)},
      {"perception", "crf_position_weight",
       "Potts weight of the CRF's 3-D position kernel over the point behind each pixel",
       SONOMAP_FIELD(perception.crf_position_weight), "--crf-position-weight", "",
       within(0, 1e3, "0: off")},
      {"perception", "crf_position_sxy_px", "Pixel std dev of the 3-D position kernel (px)",
       SONOMAP_FIELD(perception.crf_position_sxy_px), "", "", aboveUpTo(0, 1e4)},
      {"perception", "crf_position_sxyz_m", "3-D std dev of the position kernel (m)",
       SONOMAP_FIELD(perception.crf_position_sxyz_m), "", "", aboveUpTo(0, 100)},
      // realtime
      {"realtime", "enabled",
       "Real-time mode: the geometry of every frame at the sensor rate, keyframes segmented in a "
       "worker",
       SONOMAP_FIELD(realtime.enabled), "--realtime"},
      {"realtime", "sensor_rate_hz", "Replay rate of the dataset (Hz)",
       SONOMAP_FIELD(realtime.sensor_rate_hz), "--rate", "",
       within(0, 1e3, "0: as fast as possible")},
      {"realtime", "keyframe_interval", "A keyframe at least every N frames",
       SONOMAP_FIELD(realtime.keyframe_interval), "--keyframe-interval", "",
       atLeast(0, "0: the pose rule only")},
      {"realtime", "keyframe_translation_m",
       "... or when the sensor moved this far since the last keyframe (m)",
       SONOMAP_FIELD(realtime.keyframe_translation_m), "", "", atLeast(0)},
      {"realtime", "keyframe_rotation_deg", "... or turned this much since the last keyframe (deg)",
       SONOMAP_FIELD(realtime.keyframe_rotation_deg), "", "", atLeast(0)},
      {"realtime", "queue_capacity",
       "Frames waiting for geometry; when full, the oldest is dropped",
       SONOMAP_FIELD(realtime.queue_capacity), "", "", within(1, 1024)},
      // output
      {"output", "ply", "Write map.ply (RGB) and map_material.ply", SONOMAP_FIELD(output.ply)},
      {"output", "octomap", "Write map.ot and map_material.ot (OctoMap ColorOcTree)",
       SONOMAP_FIELD(output.octomap)},
      {"output", "mesh", "Surface mesh with materials: none, glb, gltf or obj",
       choice(SONOMAP_FIELD(output.mesh),
              {MeshFormat::kNone, MeshFormat::kGlb, MeshFormat::kGltf, MeshFormat::kObj},
              &parseMeshFormat),
       "--mesh"},
      {"output", "acoustics", "Write acoustics.json (areas, volume, RT60 per octave band)",
       SONOMAP_FIELD(output.acoustics)},
      {"output", "render_map", "Write map_color.png and map_material.png",
       SONOMAP_FIELD(output.render_map), "", "--no-renders"},
      {"output", "render_frames", "Frame indices drawn as figures (image, CNN, CRF)",
       SONOMAP_FIELD(output.render_frames), "--render-frames"},
      {"output", "render_width_px", "Width of the renders (px)",
       SONOMAP_FIELD(output.render_width_px), "", "", within(16, 8192)},
      {"output", "render_height_px", "Height of the renders (px)",
       SONOMAP_FIELD(output.render_height_px), "", "", within(16, 8192)},
      {"output", "view_azimuth_deg", "Azimuth of the map renders' view (deg)",
       SONOMAP_FIELD(output.view_azimuth_deg), "", "", anyFinite()},
      {"output", "view_elevation_deg", "Elevation of the map renders' view (deg)",
       SONOMAP_FIELD(output.view_elevation_deg), "", "", within(-90, 90)},
      // checkpoint
      {"checkpoint", "every_frames",
       "Write checkpoint.smap every N frames (continue with sonomap map --resume)",
       SONOMAP_FIELD(checkpoint.every_frames), "--checkpoint-every", "", atLeast(0, "0: never")},
  };
}

#undef SONOMAP_FIELD

constexpr std::string_view kSections[] = {"input",    "map",    "perception",
                                          "realtime", "output", "checkpoint"};

std::string joined(const std::vector<std::string>& items, std::string_view separator) {
  std::string out;
  for (const std::string& item : items) {
    if (!out.empty()) out.append(separator);
    out.append(item);
  }
  return out;
}

// Shortest text that reads back as the same double ("0.05", not "0.050000000000000003").
std::string number(double v) { return fmt::format("{}", v); }

std::string quoted(const std::string& text) {
  YAML::Emitter out;
  out << YAML::DoubleQuoted << text;
  return out.c_str();
}

// Words of `text` on lines of at most `width` characters, each line starting with `prefix`.
std::string wrapped(std::string_view text, std::string_view prefix, std::size_t width) {
  std::string out;
  std::string line(prefix);
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find(' ', start);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view word = text.substr(start, end - start);
    if (line.size() > prefix.size() && line.size() + 1 + word.size() > width) {
      out += line + "\n";
      line = prefix;
    }
    if (line.size() > prefix.size()) line += ' ';
    line += word;
    start = end + 1;
  }
  return out + line + "\n";
}

}  // namespace

bool OptionRange::contains(double value) const {
  if (!std::isfinite(value)) return false;
  const bool above_min = min_exclusive ? value > min : value >= min;
  const bool below_max = max_exclusive ? value < max : value <= max;
  return above_min && below_max;
}

std::string OptionRange::rule() const {
  std::string rule;
  if (min > -kInf && max < kInf) {
    rule = fmt::format("in {}{}, {}{}", min_exclusive ? "(" : "[", number(min), number(max),
                       max_exclusive ? ")" : "]");
  } else if (min > -kInf) {
    rule = fmt::format("{} {}", min_exclusive ? ">" : ">=", number(min));
  } else if (max < kInf) {
    rule = fmt::format("{} {}", max_exclusive ? "<" : "<=", number(max));
  } else {
    rule = "finite";
  }
  return note.empty() ? rule : fmt::format("{} ({})", rule, note);
}

std::string OptionRange::hint() const {
  if (min > -kInf || max < kInf) return rule();
  return std::string(note);
}

std::string MapOption::name() const { return fmt::format("{}.{}", section, key); }

std::string MapOption::label() const {
  const std::string_view shown = flag.empty() ? off_flag : flag;
  return shown.empty() ? name() : fmt::format("{} ({})", name(), shown);
}

std::string MapOption::yamlValue(const MapConfig& config) const {
  // Reading does not modify the config; the field accessor just has one signature.
  MapConfig& c = const_cast<MapConfig&>(config);
  return std::visit(
      [&c](const auto& field) -> std::string {
        using A = std::decay_t<decltype(field)>;
        if constexpr (std::is_same_v<A, ChoiceField>) {
          return std::string(field.get(c));
        } else {
          const auto& v = field(c);
          using T = std::decay_t<decltype(v)>;
          if constexpr (std::is_same_v<T, bool>) return v ? "true" : "false";
          if constexpr (std::is_same_v<T, int>) return std::to_string(v);
          if constexpr (std::is_same_v<T, double>) return number(v);
          if constexpr (std::is_same_v<T, std::string>) return quoted(v);
          if constexpr (std::is_same_v<T, std::vector<double>> ||
                        std::is_same_v<T, std::vector<std::size_t>>) {
            std::vector<std::string> items;
            for (const auto item : v) items.push_back(fmt::format("{}", item));
            std::string list = "[";
            list.append(joined(items, ", ")).push_back(']');
            return list;
          }
        }
      },
      access);
}

std::string MapOption::typeName() const {
  return std::visit(
      [](const auto& field) -> std::string {
        using A = std::decay_t<decltype(field)>;
        if constexpr (std::is_same_v<A, ChoiceField>) {
          return "one of: " + joined(field.names, ", ");
        } else {
          using T = std::decay_t<decltype(field(std::declval<MapConfig&>()))>;
          if constexpr (std::is_same_v<T, bool>) return "true or false";
          if constexpr (std::is_same_v<T, int>) return "an integer";
          if constexpr (std::is_same_v<T, double>) return "a number";
          if constexpr (std::is_same_v<T, std::string>) return "a string";
          if constexpr (std::is_same_v<T, std::vector<double>>) return "a list of numbers";
          if constexpr (std::is_same_v<T, std::vector<std::size_t>>)
            return "a list of frame indices";
        }
      },
      access);
}

std::string MapOption::rangeHint() const { return isNumber() ? range.hint() : std::string(); }

bool MapOption::isNumber() const {
  return std::holds_alternative<OptionField<int>>(access) ||
         std::holds_alternative<OptionField<double>>(access);
}

double MapOption::numberValue(const MapConfig& config) const {
  MapConfig& c = const_cast<MapConfig&>(config);
  if (const auto* f = std::get_if<OptionField<int>>(&access)) return (*f)(c);
  return (*std::get_if<OptionField<double>>(&access))(c);
}

std::span<const MapOption> mapOptions() {
  static const std::vector<MapOption> table = buildTable();
  return table;
}

std::span<const std::string_view> mapConfigSections() { return kSections; }

const MapOption* findMapOption(std::string_view section, std::string_view key) {
  for (const MapOption& option : mapOptions()) {
    if (option.section == section && option.key == key) return &option;
  }
  return nullptr;
}

std::string mapConfigExampleYaml() {
  const MapConfig defaults;
  std::string out =
      "# sonomap map --config config/example.yaml <dataset> -o <dir>\n"
      "# Every key with its default. Flags given on the command line override the file.\n"
      "# Keys are checked: an unknown key, a wrong type or an out-of-range value is an error\n"
      "# naming the line. Written by `sonomap config`; docs/config.md has the tables.\n";
  for (const std::string_view section : kSections) {
    out += fmt::format("\n{}:\n", section);
    for (const MapOption& option : mapOptions()) {
      if (option.section != section) continue;
      std::string text(option.description);
      if (const std::string hint = option.rangeHint(); !hint.empty()) text += "; " + hint;
      out += wrapped(text, "  # ", 100);
      out += fmt::format("  {}: {}\n", option.key, option.yamlValue(defaults));
    }
  }
  return out;
}

std::string mapOptionsMarkdown() {
  const MapConfig defaults;
  // A table cell: '|' would end it.
  const auto cell = [](std::string text) {
    std::string out;
    for (const char ch : text) {
      if (ch == '|') out.push_back('\\');
      out.push_back(ch);
    }
    return out;
  };
  std::string out;
  for (const std::string_view section : kSections) {
    out += fmt::format("### `{}`\n\n| key | default | values | flag | description |\n", section);
    out += "|---|---|---|---|---|\n";
    for (const MapOption& option : mapOptions()) {
      if (option.section != section) continue;
      std::string values = option.typeName();
      if (const std::string hint = option.rangeHint(); !hint.empty()) values += ", " + hint;
      std::vector<std::string> flags;
      if (!option.flag.empty()) flags.push_back(fmt::format("`{}`", option.flag));
      if (!option.off_flag.empty()) flags.push_back(fmt::format("`{}`", option.off_flag));
      out += fmt::format("| `{}` | `{}` | {} | {} | {} |\n", option.key,
                         cell(option.yamlValue(defaults)), cell(values), joined(flags, " "),
                         cell(std::string(option.description)));
    }
    out += "\n";
  }
  return out;
}

}  // namespace sonomap::pipeline
