#include "sonomap/pipeline/map_config.hpp"

#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include <yaml-cpp/yaml.h>

namespace sonomap::pipeline {
namespace {

// yaml-cpp marks are 0-based; editors count from 1.
std::string where(const std::string& source, const YAML::Mark& mark) {
  if (mark.line < 0) return source;
  return source + ":" + std::to_string(mark.line + 1) + ":" + std::to_string(mark.column + 1);
}

// One key of a section: reads its node into the config, or returns the problem.
using FieldReader = std::function<Status(const YAML::Node&)>;
struct Field {
  std::string_view key;
  FieldReader read;
};

template <typename T>
Status readScalar(const YAML::Node& node, T& out, std::string_view type_name) {
  if (!node.IsScalar())
    return makeError("expected {}, got a {}", type_name,
                     node.IsSequence() ? "list"
                     : node.IsMap()    ? "map"
                                       : "null");
  try {
    out = node.as<T>();
  } catch (const YAML::Exception&) {
    return makeError("expected {}, got '{}'", type_name, node.Scalar());
  }
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(out)) return makeError("expected a finite number, got '{}'", node.Scalar());
  }
  return {};
}

FieldReader number(double& out) {
  return [&out](const YAML::Node& n) { return readScalar(n, out, "a number"); };
}
FieldReader integer(int& out) {
  return [&out](const YAML::Node& n) { return readScalar(n, out, "an integer"); };
}
FieldReader boolean(bool& out) {
  return [&out](const YAML::Node& n) { return readScalar(n, out, "true or false"); };
}
FieldReader text(std::string& out) {
  return [&out](const YAML::Node& n) { return readScalar(n, out, "a string"); };
}
FieldReader numberList(std::vector<double>& out) {
  return [&out](const YAML::Node& n) -> Status {
    if (!n.IsSequence()) return makeError("expected a list of numbers");
    out.clear();
    for (const auto& item : n) {
      double v = 0.0;
      if (Status s = readScalar(item, v, "a number"); !s) return s;
      out.push_back(v);
    }
    return {};
  };
}
FieldReader indexList(std::vector<std::size_t>& out) {
  return [&out](const YAML::Node& n) -> Status {
    if (!n.IsSequence()) return makeError("expected a list of frame indices");
    out.clear();
    for (const auto& item : n) {
      long long v = 0;
      if (Status s = readScalar(item, v, "a frame index"); !s) return s;
      if (v < 0) return makeError("frame index {} is negative", v);
      out.push_back(static_cast<std::size_t>(v));
    }
    return {};
  };
}
template <typename E>
FieldReader choice(E& out, Expected<E> (*parse)(std::string_view)) {
  return [&out, parse](const YAML::Node& n) -> Status {
    std::string s;
    if (Status st = readScalar(n, s, "a string"); !st) return st;
    auto value = parse(s);
    if (!value) return value.error();
    out = *value;
    return {};
  };
}

Status readSection(const YAML::Node& node, std::string_view section,
                   const std::vector<Field>& fields, const std::string& source) {
  if (node.IsNull()) return {};
  if (!node.IsMap()) {
    return makeError("{}: '{}' must be a map of keys", where(source, node.Mark()), section);
  }
  std::map<std::string, int> seen_line;  // a repeated key would silently override the first
  for (const auto& entry : node) {
    const auto key = entry.first.as<std::string>();
    if (const auto [it, fresh] = seen_line.emplace(key, entry.first.Mark().line + 1); !fresh) {
      return makeError("{}: key '{}.{}' is given twice (first on line {})",
                       where(source, entry.first.Mark()), section, key, it->second);
    }
    const Field* field = nullptr;
    for (const Field& f : fields) {
      if (f.key == key) field = &f;
    }
    if (field == nullptr) {
      std::string known;
      for (const Field& f : fields) known += (known.empty() ? "" : ", ") + std::string(f.key);
      return makeError("{}: unknown key '{}.{}' (keys of '{}': {})",
                       where(source, entry.first.Mark()), section, key, section, known);
    }
    if (Status s = field->read(entry.second); !s) {
      return makeError("{}: {}.{}: {}", where(source, entry.second.Mark()), section, key,
                       s.error().message);
    }
  }
  return {};
}

Status requireRange(bool ok, std::string_view key, std::string_view rule, double value) {
  if (ok) return {};
  return makeError("{} = {}: must be {}", key, value, rule);
}

}  // namespace

std::string_view toString(CrfMode mode) { return mode == CrfMode::kLab ? "lab" : "rgb"; }

std::string_view toString(MeshFormat format) {
  switch (format) {
    case MeshFormat::kNone:
      return "none";
    case MeshFormat::kGlb:
      return "glb";
    case MeshFormat::kGltf:
      return "gltf";
    case MeshFormat::kObj:
      return "obj";
  }
  return "none";
}

Expected<CrfMode> parseCrfMode(std::string_view text) {
  if (text == "rgb") return CrfMode::kRgb;
  if (text == "lab") return CrfMode::kLab;
  return makeError("CRF mode '{}' is not one of: rgb, lab", text);
}

std::string_view toString(LabelSource source) {
  return source == LabelSource::kProjection ? "projection" : "color";
}

Expected<LabelSource> parseLabelSource(std::string_view text) {
  if (text == "color") return LabelSource::kColor;
  if (text == "projection") return LabelSource::kProjection;
  return makeError("label source '{}' is not one of: color, projection", text);
}

std::string_view toString(LabelFusion fusion) {
  return fusion == LabelFusion::kConfidence ? "confidence" : "count";
}

Expected<LabelFusion> parseLabelFusion(std::string_view text) {
  if (text == "count") return LabelFusion::kCount;
  if (text == "confidence") return LabelFusion::kConfidence;
  return makeError("label fusion '{}' is not one of: count, confidence", text);
}

Expected<MeshFormat> parseMeshFormat(std::string_view text) {
  for (const MeshFormat f :
       {MeshFormat::kNone, MeshFormat::kGlb, MeshFormat::kGltf, MeshFormat::kObj}) {
    if (text == toString(f)) return f;
  }
  return makeError("mesh format '{}' is not one of: none, glb, gltf, obj", text);
}

std::string_view toString(RayMode mode) {
  switch (mode) {
    case RayMode::kOctant:
      return "octant";
    case RayMode::kExact:
      return "exact";
    case RayMode::kVoxel:
      return "voxel";
  }
  return "octant";
}

Expected<RayMode> parseRayMode(std::string_view text) {
  for (const RayMode m : {RayMode::kOctant, RayMode::kExact, RayMode::kVoxel}) {
    if (text == toString(m)) return m;
  }
  return makeError("ray mode '{}' is not one of: octant, exact, voxel", text);
}

Status MapConfig::validate() const {
  // Every number must be finite first: NaN fails every comparison only by luck of the rule's
  // spelling, and inf passes ">= 0" (flags such as --max-range nan reach here unparsed by YAML).
  const auto check = [](bool ok, std::string_view key, std::string_view rule, double value) {
    if (!std::isfinite(value))
      return requireRange(false, key, fmt::format("finite and {}", rule), value);
    return requireRange(ok, key, rule, value);
  };
  const auto finite = [](std::string_view key, double value) {
    return requireRange(std::isfinite(value), key, "finite", value);
  };
  for (const Status& s : {
           check(input.stride_px >= 1, "input.stride_px (--stride)", ">= 1", input.stride_px),
           check(input.min_depth_m >= 0.0, "input.min_depth_m (--min-depth)", ">= 0",
                 input.min_depth_m),
           check(input.max_depth_m > input.min_depth_m, "input.max_depth_m (--max-depth)",
                 "greater than input.min_depth_m", input.max_depth_m),
           check(map.resolution_m >= 1e-3 && map.resolution_m <= 10.0,
                 "map.resolution_m (--resolution)", "in [0.001, 10] m", map.resolution_m),
           requireRange(std::isfinite(map.max_range_m), "map.max_range_m (--max-range)",
                        "finite (<= 0: off)", map.max_range_m),
           check(map.threads >= 1 && map.threads <= 256, "map.threads (--threads)", "in [1, 256]",
                 map.threads),
           check(map.max_memory_mib >= 0.0, "map.max_memory_mib (--max-memory)",
                 ">= 0 (0: no limit)", map.max_memory_mib),
           check(perception.cnn_threads >= 1 && perception.cnn_threads <= 256,
                 "perception.cnn_threads (--cnn-threads)", "in [1, 256]", perception.cnn_threads),
           check(perception.image_width_px >= 16 && perception.image_width_px <= 8192,
                 "perception.image_width_px (--image-width)", "in [16, 8192]",
                 perception.image_width_px),
           check(perception.image_height_px >= 16 && perception.image_height_px <= 8192,
                 "perception.image_height_px (--image-height)", "in [16, 8192]",
                 perception.image_height_px),
           check(perception.crf_iterations >= 0 && perception.crf_iterations <= 100,
                 "perception.crf_iterations", "in [0, 100]", perception.crf_iterations),
           check(perception.crf_gaussian_weight >= 0.0 && perception.crf_gaussian_weight <= 1e3,
                 "perception.crf_gaussian_weight", "in [0, 1000]", perception.crf_gaussian_weight),
           check(perception.crf_bilateral_weight >= 0.0 && perception.crf_bilateral_weight <= 1e3,
                 "perception.crf_bilateral_weight", "in [0, 1000]",
                 perception.crf_bilateral_weight),
           check(perception.crf_bilateral_sxy_px > 0.0 && perception.crf_bilateral_sxy_px <= 1e4,
                 "perception.crf_bilateral_sxy_px", "in (0, 10000]",
                 perception.crf_bilateral_sxy_px),
           check(perception.crf_bilateral_srgb > 0.0 && perception.crf_bilateral_srgb <= 1e3,
                 "perception.crf_bilateral_srgb", "in (0, 1000]", perception.crf_bilateral_srgb),
           check(perception.crf_position_weight >= 0.0 && perception.crf_position_weight <= 1e3,
                 "perception.crf_position_weight", "in [0, 1000]", perception.crf_position_weight),
           check(perception.crf_position_sxy_px > 0.0 && perception.crf_position_sxy_px <= 1e4,
                 "perception.crf_position_sxy_px", "in (0, 10000]", perception.crf_position_sxy_px),
           check(perception.crf_position_sxyz_m > 0.0 && perception.crf_position_sxyz_m <= 100.0,
                 "perception.crf_position_sxyz_m", "in (0, 100] m", perception.crf_position_sxyz_m),
           check(realtime.sensor_rate_hz >= 0.0 && realtime.sensor_rate_hz <= 1000.0,
                 "realtime.sensor_rate_hz (--rate)", "in [0, 1000] (0: as fast as possible)",
                 realtime.sensor_rate_hz),
           check(realtime.keyframe_interval >= 0,
                 "realtime.keyframe_interval (--keyframe-interval)", ">= 0",
                 realtime.keyframe_interval),
           check(realtime.keyframe_translation_m >= 0.0, "realtime.keyframe_translation_m", ">= 0",
                 realtime.keyframe_translation_m),
           check(realtime.keyframe_rotation_deg >= 0.0, "realtime.keyframe_rotation_deg", ">= 0",
                 realtime.keyframe_rotation_deg),
           check(realtime.queue_capacity >= 1 && realtime.queue_capacity <= 1024,
                 "realtime.queue_capacity", "in [1, 1024]", realtime.queue_capacity),
           check(output.render_width_px >= 16 && output.render_width_px <= 8192,
                 "output.render_width_px", "in [16, 8192]", output.render_width_px),
           check(output.render_height_px >= 16 && output.render_height_px <= 8192,
                 "output.render_height_px", "in [16, 8192]", output.render_height_px),
           finite("output.view_azimuth_deg", output.view_azimuth_deg),
           check(output.view_elevation_deg >= -90.0 && output.view_elevation_deg <= 90.0,
                 "output.view_elevation_deg", "in [-90, 90]", output.view_elevation_deg),
           check(checkpoint.every_frames >= 0, "checkpoint.every_frames (--checkpoint-every)",
                 ">= 0 (0: never)", checkpoint.every_frames),
       }) {
    if (!s) return s;
  }
  if (realtime.enabled && realtime.keyframe_interval == 0 &&
      realtime.keyframe_translation_m == 0.0 && realtime.keyframe_rotation_deg == 0.0) {
    return makeError(
        "realtime: keyframe_interval, keyframe_translation_m and keyframe_rotation_deg are all 0: "
        "no frame would ever be segmented");
  }
  if (!map.extent_m.empty()) {
    if (map.extent_m.size() != 6) {
      return makeError(
          "map.extent_m: expected 6 numbers [min_x, min_y, min_z, max_x, max_y, "
          "max_z], got {}",
          map.extent_m.size());
    }
    for (std::size_t i = 0; i < 6; ++i) {
      if (!std::isfinite(map.extent_m[i])) {
        return makeError("map.extent_m: value {} ({} of 6) is not finite", map.extent_m[i], i + 1);
      }
    }
    for (int i = 0; i < 3; ++i) {
      if (!(map.extent_m[static_cast<std::size_t>(i)] <
            map.extent_m[static_cast<std::size_t>(i + 3)])) {
        return makeError("map.extent_m: min {} must be below max {} on axis {}",
                         map.extent_m[static_cast<std::size_t>(i)],
                         map.extent_m[static_cast<std::size_t>(i + 3)], "xyz"[i]);
      }
    }
  }
  return {};
}

Expected<MapConfig> parseMapConfig(std::string_view yaml_text, const std::string& source_name,
                                   const MapConfig& base) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml_text));
  } catch (const YAML::ParserException& e) {
    return makeError("{}: invalid YAML: {}", where(source_name, e.mark), e.msg);
  } catch (const YAML::Exception& e) {
    return makeError("{}: invalid YAML: {}", source_name, e.what());
  }
  MapConfig c = base;
  if (root.IsNull()) return c;  // an empty file: all defaults
  bool rays_given = false;
  std::optional<bool> legacy_exact_rays;
  if (!root.IsMap()) {
    return makeError(
        "{}: the config must be a map of sections (input, map, perception, "
        "realtime, output, checkpoint)",
        where(source_name, root.Mark()));
  }
  const std::vector<std::pair<std::string_view, std::vector<Field>>> sections = {
      {"input",
       {{"frames", text(c.input.frames)},
        {"stride_px", integer(c.input.stride_px)},
        {"min_depth_m", number(c.input.min_depth_m)},
        {"max_depth_m", number(c.input.max_depth_m)},
        {"bag_depth_topic", text(c.input.bag.depth_topic)},
        {"bag_color_topic", text(c.input.bag.color_topic)},
        {"bag_camera_info_topic", text(c.input.bag.camera_info_topic)},
        {"bag_world_frame", text(c.input.bag.world_frame)},
        {"bag_sensor_frame", text(c.input.bag.sensor_frame)}}},
      {"map",
       {{"resolution_m", number(c.map.resolution_m)},
        {"max_range_m", number(c.map.max_range_m)},
        {"threads", integer(c.map.threads)},
        {"rays",
         [&](const YAML::Node& n) {
           rays_given = true;
           return choice(c.map.rays, &parseRayMode)(n);
         }},
        // Before `rays` existed: true = exact, false = the default.
        {"exact_rays",
         [&](const YAML::Node& n) -> Status {
           bool exact = false;
           if (Status s = readScalar(n, exact, "true or false"); !s) return s;
           legacy_exact_rays = exact;
           return {};
         }},
        {"max_memory_mib", number(c.map.max_memory_mib)},
        {"extent_m", numberList(c.map.extent_m)}}},
      {"perception",
       {{"enabled", boolean(c.perception.enabled)},
        {"model", text(c.perception.model)},
        {"cnn_threads", integer(c.perception.cnn_threads)},
        {"label_source", choice(c.perception.label_source, &parseLabelSource)},
        {"geometric_prior", boolean(c.perception.geometric_prior)},
        {"fusion", choice(c.perception.fusion, &parseLabelFusion)},
        {"image_width_px", integer(c.perception.image_width_px)},
        {"image_height_px", integer(c.perception.image_height_px)},
        {"crf", boolean(c.perception.crf)},
        {"crf_mode", choice(c.perception.crf_mode, &parseCrfMode)},
        {"crf_iterations", integer(c.perception.crf_iterations)},
        {"crf_gaussian_weight", number(c.perception.crf_gaussian_weight)},
        {"crf_bilateral_weight", number(c.perception.crf_bilateral_weight)},
        {"crf_bilateral_sxy_px", number(c.perception.crf_bilateral_sxy_px)},
        {"crf_bilateral_srgb", number(c.perception.crf_bilateral_srgb)},
        {"crf_position_weight", number(c.perception.crf_position_weight)},
        {"crf_position_sxy_px", number(c.perception.crf_position_sxy_px)},
        {"crf_position_sxyz_m", number(c.perception.crf_position_sxyz_m)}}},
      {"realtime",
       {{"enabled", boolean(c.realtime.enabled)},
        {"sensor_rate_hz", number(c.realtime.sensor_rate_hz)},
        {"keyframe_interval", integer(c.realtime.keyframe_interval)},
        {"keyframe_translation_m", number(c.realtime.keyframe_translation_m)},
        {"keyframe_rotation_deg", number(c.realtime.keyframe_rotation_deg)},
        {"queue_capacity", integer(c.realtime.queue_capacity)}}},
      {"output",
       {{"ply", boolean(c.output.ply)},
        {"octomap", boolean(c.output.octomap)},
        {"mesh", choice(c.output.mesh, &parseMeshFormat)},
        {"acoustics", boolean(c.output.acoustics)},
        {"render_map", boolean(c.output.render_map)},
        {"render_frames", indexList(c.output.render_frames)},
        {"render_width_px", integer(c.output.render_width_px)},
        {"render_height_px", integer(c.output.render_height_px)},
        {"view_azimuth_deg", number(c.output.view_azimuth_deg)},
        {"view_elevation_deg", number(c.output.view_elevation_deg)}}},
      {"checkpoint", {{"every_frames", integer(c.checkpoint.every_frames)}}},
  };
  try {
    std::map<std::string, int> seen_line;
    for (const auto& entry : root) {
      const auto name = entry.first.as<std::string>();
      if (const auto [it, fresh] = seen_line.emplace(name, entry.first.Mark().line + 1); !fresh) {
        return makeError("{}: section '{}' is given twice (first on line {})",
                         where(source_name, entry.first.Mark()), name, it->second);
      }
      const std::vector<Field>* fields = nullptr;
      for (const auto& [section, section_fields] : sections) {
        if (section == name) fields = &section_fields;
      }
      if (fields == nullptr) {
        return makeError(
            "{}: unknown section '{}' (sections: input, map, perception, realtime, output, "
            "checkpoint)",
            where(source_name, entry.first.Mark()), name);
      }
      if (Status s = readSection(entry.second, name, *fields, source_name); !s) return s.error();
    }
  } catch (const YAML::Exception& e) {
    return makeError("{}: {}", where(source_name, e.mark), e.msg);
  }
  if (legacy_exact_rays) {
    if (rays_given) {
      return makeError("{}: map.exact_rays and map.rays are both given; keep map.rays",
                       source_name);
    }
    c.map.rays = *legacy_exact_rays ? RayMode::kExact : RayMode::kOctant;
  }
  if (Status s = c.validate(); !s) return makeError("{}: {}", source_name, s.error().message);
  return c;
}

Expected<MapConfig> loadMapConfig(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return makeError("{}: cannot open config file", path.string());
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return makeError("{}: read error", path.string());
  return parseMapConfig(text.str(), path.string());
}

std::string mapConfigToYaml(const MapConfig& c) {
  YAML::Emitter out;
  out.SetDoublePrecision(std::numeric_limits<double>::max_digits10);
  out << YAML::BeginMap;
  out << YAML::Key << "input" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "frames" << YAML::Value << YAML::DoubleQuoted << c.input.frames;
  out << YAML::Key << "stride_px" << YAML::Value << c.input.stride_px;
  out << YAML::Key << "min_depth_m" << YAML::Value << c.input.min_depth_m;
  out << YAML::Key << "max_depth_m" << YAML::Value << c.input.max_depth_m;
  out << YAML::Key << "bag_depth_topic" << YAML::Value << c.input.bag.depth_topic;
  out << YAML::Key << "bag_color_topic" << YAML::Value << c.input.bag.color_topic;
  out << YAML::Key << "bag_camera_info_topic" << YAML::Value << c.input.bag.camera_info_topic;
  out << YAML::Key << "bag_world_frame" << YAML::Value << YAML::DoubleQuoted
      << c.input.bag.world_frame;
  out << YAML::Key << "bag_sensor_frame" << YAML::Value << YAML::DoubleQuoted
      << c.input.bag.sensor_frame;
  out << YAML::EndMap;
  out << YAML::Key << "map" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "resolution_m" << YAML::Value << c.map.resolution_m;
  out << YAML::Key << "max_range_m" << YAML::Value << c.map.max_range_m;
  out << YAML::Key << "threads" << YAML::Value << c.map.threads;
  out << YAML::Key << "rays" << YAML::Value << std::string(toString(c.map.rays));
  out << YAML::Key << "max_memory_mib" << YAML::Value << c.map.max_memory_mib;
  out << YAML::Key << "extent_m" << YAML::Value << YAML::Flow << c.map.extent_m;
  out << YAML::EndMap;
  out << YAML::Key << "perception" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "enabled" << YAML::Value << c.perception.enabled;
  out << YAML::Key << "model" << YAML::Value << YAML::DoubleQuoted << c.perception.model;
  out << YAML::Key << "cnn_threads" << YAML::Value << c.perception.cnn_threads;
  out << YAML::Key << "label_source" << YAML::Value
      << std::string(toString(c.perception.label_source));
  out << YAML::Key << "geometric_prior" << YAML::Value << c.perception.geometric_prior;
  out << YAML::Key << "fusion" << YAML::Value << std::string(toString(c.perception.fusion));
  out << YAML::Key << "image_width_px" << YAML::Value << c.perception.image_width_px;
  out << YAML::Key << "image_height_px" << YAML::Value << c.perception.image_height_px;
  out << YAML::Key << "crf" << YAML::Value << c.perception.crf;
  out << YAML::Key << "crf_mode" << YAML::Value << std::string(toString(c.perception.crf_mode));
  out << YAML::Key << "crf_iterations" << YAML::Value << c.perception.crf_iterations;
  out << YAML::Key << "crf_gaussian_weight" << YAML::Value << c.perception.crf_gaussian_weight;
  out << YAML::Key << "crf_bilateral_weight" << YAML::Value << c.perception.crf_bilateral_weight;
  out << YAML::Key << "crf_bilateral_sxy_px" << YAML::Value << c.perception.crf_bilateral_sxy_px;
  out << YAML::Key << "crf_bilateral_srgb" << YAML::Value << c.perception.crf_bilateral_srgb;
  out << YAML::Key << "crf_position_weight" << YAML::Value << c.perception.crf_position_weight;
  out << YAML::Key << "crf_position_sxy_px" << YAML::Value << c.perception.crf_position_sxy_px;
  out << YAML::Key << "crf_position_sxyz_m" << YAML::Value << c.perception.crf_position_sxyz_m;
  out << YAML::EndMap;
  out << YAML::Key << "realtime" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "enabled" << YAML::Value << c.realtime.enabled;
  out << YAML::Key << "sensor_rate_hz" << YAML::Value << c.realtime.sensor_rate_hz;
  out << YAML::Key << "keyframe_interval" << YAML::Value << c.realtime.keyframe_interval;
  out << YAML::Key << "keyframe_translation_m" << YAML::Value << c.realtime.keyframe_translation_m;
  out << YAML::Key << "keyframe_rotation_deg" << YAML::Value << c.realtime.keyframe_rotation_deg;
  out << YAML::Key << "queue_capacity" << YAML::Value << c.realtime.queue_capacity;
  out << YAML::EndMap;
  out << YAML::Key << "output" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "ply" << YAML::Value << c.output.ply;
  out << YAML::Key << "octomap" << YAML::Value << c.output.octomap;
  out << YAML::Key << "mesh" << YAML::Value << std::string(toString(c.output.mesh));
  out << YAML::Key << "acoustics" << YAML::Value << c.output.acoustics;
  out << YAML::Key << "render_map" << YAML::Value << c.output.render_map;
  out << YAML::Key << "render_frames" << YAML::Value << YAML::Flow << c.output.render_frames;
  out << YAML::Key << "render_width_px" << YAML::Value << c.output.render_width_px;
  out << YAML::Key << "render_height_px" << YAML::Value << c.output.render_height_px;
  out << YAML::Key << "view_azimuth_deg" << YAML::Value << c.output.view_azimuth_deg;
  out << YAML::Key << "view_elevation_deg" << YAML::Value << c.output.view_elevation_deg;
  out << YAML::EndMap;
  out << YAML::Key << "checkpoint" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "every_frames" << YAML::Value << c.checkpoint.every_frames;
  out << YAML::EndMap;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace sonomap::pipeline
