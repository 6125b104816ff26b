#include "sonomap/pipeline/map_config.hpp"

#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <type_traits>
#include <variant>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "sonomap/pipeline/map_options.hpp"

namespace sonomap::pipeline {
namespace {

// yaml-cpp marks are 0-based; editors count from 1.
std::string where(const std::string& source, const YAML::Mark& mark) {
  if (mark.line < 0) return source;
  return source + ":" + std::to_string(mark.line + 1) + ":" + std::to_string(mark.column + 1);
}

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

// Reads `node` into the option's field of `c`, or returns the problem.
Status readOption(const MapOption& option, const YAML::Node& node, MapConfig& c) {
  const std::string type = option.typeName();
  return std::visit(
      [&](const auto& access) -> Status {
        using A = std::decay_t<decltype(access)>;
        if constexpr (std::is_same_v<A, ChoiceField>) {
          std::string text;
          if (Status s = readScalar(node, text, "a string"); !s) return s;
          return access.set(c, text);
        } else {
          auto& field = access(c);
          using T = std::decay_t<decltype(field)>;
          if constexpr (std::is_same_v<T, std::vector<double>>) {
            if (!node.IsSequence()) return makeError("expected {}", type);
            field.clear();
            for (const auto& item : node) {
              double v = 0.0;
              if (Status s = readScalar(item, v, "a number"); !s) return s;
              field.push_back(v);
            }
            return {};
          } else if constexpr (std::is_same_v<T, std::vector<std::size_t>>) {
            if (!node.IsSequence()) return makeError("expected {}", type);
            field.clear();
            for (const auto& item : node) {
              long long v = 0;
              if (Status s = readScalar(item, v, "a frame index"); !s) return s;
              if (v < 0) return makeError("frame index {} is negative", v);
              field.push_back(static_cast<std::size_t>(v));
            }
            return {};
          } else {
            return readScalar(node, field, type);
          }
        }
      },
      option.access);
}

// A key the table does not hold: `exact_rays`, before `rays` existed (true = exact).
struct LegacyKeys {
  std::optional<bool> exact_rays;
  bool rays_given = false;  // both given: which wins would be a guess
};

Status readSection(const YAML::Node& node, std::string_view section, MapConfig& c,
                   LegacyKeys& legacy, const std::string& source) {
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
    Status read;
    if (section == "map" && key == "exact_rays") {
      bool exact = false;
      read = readScalar(entry.second, exact, "true or false");
      if (read) legacy.exact_rays = exact;
    } else if (const MapOption* option = findMapOption(section, key); option != nullptr) {
      read = readOption(*option, entry.second, c);
      legacy.rays_given = legacy.rays_given || (section == "map" && key == "rays");
    } else {
      std::string known;
      for (const MapOption& o : mapOptions()) {
        if (o.section == section) known += (known.empty() ? "" : ", ") + std::string(o.key);
      }
      return makeError("{}: unknown key '{}.{}' (keys of '{}': {})",
                       where(source, entry.first.Mark()), section, key, section, known);
    }
    if (!read) {
      return makeError("{}: {}.{}: {}", where(source, entry.second.Mark()), section, key,
                       read.error().message);
    }
  }
  return {};
}

std::string sectionList() {
  std::string out;
  for (const std::string_view s : mapConfigSections())
    out += (out.empty() ? "" : ", ") + std::string(s);
  return out;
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
  // Every number, finite first: NaN fails every comparison only by luck of the rule's spelling,
  // and inf passes ">= 0" (flags such as --max-range nan reach here unparsed by YAML).
  for (const MapOption& option : mapOptions()) {
    if (!option.isNumber()) continue;
    const double value = option.numberValue(*this);
    if (option.range.contains(value)) continue;
    const std::string rule = option.range.rule();
    return makeError(
        "{} = {}: must be {}", option.label(), value,
        std::isfinite(value) || rule.starts_with("finite") ? rule : "finite and " + rule);
  }
  if (!(input.max_depth_m > input.min_depth_m)) {
    return makeError("{} = {}: must be greater than input.min_depth_m ({})",
                     findMapOption("input", "max_depth_m")->label(), input.max_depth_m,
                     input.min_depth_m);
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
  if (!root.IsMap()) {
    return makeError("{}: the config must be a map of sections ({})",
                     where(source_name, root.Mark()), sectionList());
  }
  LegacyKeys legacy;
  try {
    std::map<std::string, int> seen_line;
    for (const auto& entry : root) {
      const auto name = entry.first.as<std::string>();
      if (const auto [it, fresh] = seen_line.emplace(name, entry.first.Mark().line + 1); !fresh) {
        return makeError("{}: section '{}' is given twice (first on line {})",
                         where(source_name, entry.first.Mark()), name, it->second);
      }
      bool known = false;
      for (const std::string_view section : mapConfigSections()) known = known || section == name;
      if (!known) {
        return makeError("{}: unknown section '{}' (sections: {})",
                         where(source_name, entry.first.Mark()), name, sectionList());
      }
      if (Status s = readSection(entry.second, name, c, legacy, source_name); !s) {
        return s.error();
      }
    }
  } catch (const YAML::Exception& e) {
    return makeError("{}: {}", where(source_name, e.mark), e.msg);
  }
  if (legacy.exact_rays) {
    if (legacy.rays_given) {
      return makeError("{}: map.exact_rays and map.rays are both given; keep map.rays",
                       source_name);
    }
    c.map.rays = *legacy.exact_rays ? RayMode::kExact : RayMode::kOctant;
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
  std::string out;
  for (const std::string_view section : mapConfigSections()) {
    out += std::string(section) + ":\n";
    for (const MapOption& option : mapOptions()) {
      if (option.section == section)
        out += fmt::format("  {}: {}\n", option.key, option.yamlValue(c));
    }
  }
  return out;
}

}  // namespace sonomap::pipeline
