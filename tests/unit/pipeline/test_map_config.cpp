#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "sonomap/pipeline/map_config.hpp"
#include "sonomap/pipeline/map_options.hpp"

namespace sonomap::pipeline {
namespace {

Expected<MapConfig> parse(std::string_view text) { return parseMapConfig(text, "test.yaml"); }

std::string errorOf(std::string_view text) {
  auto c = parse(text);
  EXPECT_FALSE(static_cast<bool>(c)) << text;
  return c ? std::string() : c.error().message;
}

TEST(MapConfig, EmptyTextGivesDefaults) {
  auto c = parse("");
  ASSERT_TRUE(c) << c.error().message;
  const MapConfig d;
  EXPECT_EQ(c->map.resolution_m, d.map.resolution_m);
  EXPECT_EQ(c->perception.image_width_px, 320);
  EXPECT_EQ(c->perception.image_height_px, 240);
  EXPECT_FALSE(c->realtime.enabled);
  EXPECT_EQ(c->output.mesh, MeshFormat::kGlb);
  EXPECT_TRUE(d.validate());
}

TEST(MapConfig, ReadsEverySection) {
  auto c = parse(R"(
input:
  frames: "10:20"
  stride_px: 2
  min_depth_m: 0.2
  max_depth_m: 3.5
map:
  resolution_m: 0.02
  max_range_m: 3
  threads: 1
  rays: voxel
  max_memory_mib: 512
  extent_m: [-5, -5, -1, 5, 5, 3]
perception:
  enabled: false
  model: ade32_scores
  cnn_threads: 2
  image_width_px: 640
  image_height_px: 480
  label_source: projection
  geometric_prior: false
  fusion: confidence
  crf: false
  crf_mode: lab
  crf_iterations: 3
  crf_bilateral_sxy_px: 50
  crf_position_weight: 4
realtime:
  enabled: true
  sensor_rate_hz: 15
  keyframe_interval: 5
  keyframe_translation_m: 0.5
  keyframe_rotation_deg: 30
  queue_capacity: 8
output:
  ply: false
  octomap: false
  mesh: obj
  acoustics: false
  render_map: false
  render_frames: [0, 7]
  render_width_px: 640
  render_height_px: 480
  view_azimuth_deg: 30
  view_elevation_deg: 45
checkpoint:
  every_frames: 0
)");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->input.frames, "10:20");
  EXPECT_EQ(c->input.stride_px, 2);
  EXPECT_DOUBLE_EQ(c->input.min_depth_m, 0.2);
  EXPECT_DOUBLE_EQ(c->input.max_depth_m, 3.5);
  EXPECT_DOUBLE_EQ(c->map.resolution_m, 0.02);
  EXPECT_DOUBLE_EQ(c->map.max_range_m, 3.0);
  EXPECT_EQ(c->map.threads, 1);
  EXPECT_EQ(c->map.rays, RayMode::kVoxel);
  EXPECT_DOUBLE_EQ(c->map.max_memory_mib, 512.0);
  EXPECT_EQ(c->map.extent_m, (std::vector<double>{-5, -5, -1, 5, 5, 3}));
  EXPECT_FALSE(c->perception.enabled);
  EXPECT_EQ(c->perception.model, "ade32_scores");
  EXPECT_EQ(c->perception.cnn_threads, 2);
  EXPECT_EQ(c->perception.image_width_px, 640);
  EXPECT_EQ(c->perception.image_height_px, 480);
  EXPECT_FALSE(c->perception.crf);
  EXPECT_FALSE(c->perception.geometric_prior);
  EXPECT_EQ(c->perception.fusion, LabelFusion::kConfidence);
  EXPECT_EQ(c->perception.label_source, LabelSource::kProjection);
  EXPECT_EQ(c->perception.crf_bilateral_sxy_px, 50.0);
  EXPECT_EQ(c->perception.crf_position_weight, 4.0);
  EXPECT_EQ(c->perception.crf_mode, CrfMode::kLab);
  EXPECT_EQ(c->perception.crf_iterations, 3);
  EXPECT_TRUE(c->realtime.enabled);
  EXPECT_DOUBLE_EQ(c->realtime.sensor_rate_hz, 15.0);
  EXPECT_EQ(c->realtime.keyframe_interval, 5);
  EXPECT_DOUBLE_EQ(c->realtime.keyframe_translation_m, 0.5);
  EXPECT_DOUBLE_EQ(c->realtime.keyframe_rotation_deg, 30.0);
  EXPECT_EQ(c->realtime.queue_capacity, 8);
  EXPECT_FALSE(c->output.ply);
  EXPECT_FALSE(c->output.octomap);
  EXPECT_EQ(c->output.mesh, MeshFormat::kObj);
  EXPECT_FALSE(c->output.acoustics);
  EXPECT_FALSE(c->output.render_map);
  EXPECT_EQ(c->output.render_frames, (std::vector<std::size_t>{0, 7}));
  EXPECT_EQ(c->output.render_width_px, 640);
  EXPECT_EQ(c->output.render_height_px, 480);
  EXPECT_DOUBLE_EQ(c->output.view_azimuth_deg, 30.0);
  EXPECT_DOUBLE_EQ(c->output.view_elevation_deg, 45.0);
  EXPECT_EQ(c->checkpoint.every_frames, 0);
}

TEST(MapConfig, YamlRoundTripIsExact) {
  MapConfig c;
  c.map.resolution_m = 0.1 + 0.2;  // not exactly representable in short decimal
  c.map.extent_m = {-1.5, -2, -0.25, 3, 4, 2.5};
  c.perception.model = "my model.onnx";
  c.perception.crf_mode = CrfMode::kLab;
  c.output.mesh = MeshFormat::kNone;
  c.output.render_frames = {3, 1, 4};
  c.realtime.enabled = true;
  c.input.frames = "5:";
  const std::string yaml = mapConfigToYaml(c);
  auto back = parse(yaml);
  ASSERT_TRUE(back) << back.error().message << "\n" << yaml;
  EXPECT_EQ(mapConfigToYaml(*back), yaml);
  EXPECT_EQ(back->map.resolution_m, c.map.resolution_m);
  EXPECT_EQ(back->map.extent_m, c.map.extent_m);
  EXPECT_EQ(back->perception.model, c.perception.model);
  EXPECT_EQ(back->output.render_frames, c.output.render_frames);
  EXPECT_EQ(back->input.frames, "5:");
}

TEST(MapConfig, RepeatedKeysAndSectionsAreErrors) {
  // The last value used to win silently (0.5 m instead of 0.05 m).
  std::string e = errorOf("map:\n  resolution_m: 0.05\n  resolution_m: 0.5\n");
  EXPECT_NE(e.find("test.yaml:3:3"), std::string::npos) << e;
  EXPECT_NE(e.find("key 'map.resolution_m' is given twice (first on line 2)"), std::string::npos)
      << e;
  e = errorOf("map:\n  threads: 1\ninput:\n  stride_px: 2\nmap:\n  threads: 2\n");
  EXPECT_NE(e.find("section 'map' is given twice (first on line 1)"), std::string::npos) << e;
}

TEST(MapConfig, UnknownKeyNamesLineAndKnownKeys) {
  const std::string e = errorOf("map:\n  resolution_m: 0.05\n  resolutoin: 0.1\n");
  EXPECT_NE(e.find("test.yaml:3:3"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'map.resolutoin'"), std::string::npos) << e;
  EXPECT_NE(e.find("resolution_m"), std::string::npos) << e;
}

TEST(MapConfig, UnknownSectionIsAnError) {
  const std::string e = errorOf("mapping:\n  resolution_m: 0.05\n");
  EXPECT_NE(e.find("test.yaml:1:1: unknown section 'mapping'"), std::string::npos) << e;
}

TEST(MapConfig, WrongTypesNameKeyAndValue) {
  std::string e = errorOf("map:\n  resolution_m: fine\n");
  EXPECT_NE(e.find("test.yaml:2:17: map.resolution_m: expected a number, got 'fine'"),
            std::string::npos)
      << e;
  e = errorOf("map:\n  threads: 1.5\n");
  EXPECT_NE(e.find("map.threads: expected an integer, got '1.5'"), std::string::npos) << e;
  e = errorOf("map:\n  exact_rays: maybe\n");
  EXPECT_NE(e.find("map.exact_rays: expected true or false"), std::string::npos) << e;
  e = errorOf("map:\n  rays: all\n");
  EXPECT_NE(e.find("map.rays: ray mode 'all' is not one of: octant, exact, voxel"),
            std::string::npos)
      << e;
  e = errorOf("map:\n  resolution_m: [1, 2]\n");
  EXPECT_NE(e.find("expected a number, got a list"), std::string::npos) << e;
  e = errorOf("map:\n  resolution_m: .nan\n");
  EXPECT_NE(e.find("expected a finite number"), std::string::npos) << e;
  e = errorOf("perception:\n  crf_mode: hsv\n");
  EXPECT_NE(e.find("CRF mode 'hsv' is not one of: rgb, lab"), std::string::npos) << e;
  e = errorOf("perception:\n  label_source: lidar\n");
  EXPECT_NE(e.find("label source 'lidar' is not one of: color, projection"), std::string::npos)
      << e;
  e = errorOf("perception:\n  fusion: bayes\n");
  EXPECT_NE(e.find("label fusion 'bayes' is not one of: count, confidence"), std::string::npos)
      << e;
  e = errorOf("perception:\n  crf_position_sxyz_m: 0\n");
  EXPECT_NE(e.find("perception.crf_position_sxyz_m"), std::string::npos) << e;
  e = errorOf("output:\n  render_frames: [1, -2]\n");
  EXPECT_NE(e.find("frame index -2 is negative"), std::string::npos) << e;
  e = errorOf("map: 3\n");
  EXPECT_NE(e.find("'map' must be a map of keys"), std::string::npos) << e;
  e = errorOf("- 1\n- 2\n");
  EXPECT_NE(e.find("the config must be a map of sections"), std::string::npos) << e;
}

TEST(MapConfig, OutOfRangeValuesAreRejected) {
  EXPECT_NE(
      errorOf("map:\n  resolution_m: 0\n").find("map.resolution_m (--resolution) = 0: must be in"),
      std::string::npos);
  EXPECT_NE(errorOf("map:\n  threads: 0\n").find("map.threads"), std::string::npos);
  EXPECT_NE(errorOf("input:\n  min_depth_m: 2\n  max_depth_m: 1\n").find("input.max_depth_m"),
            std::string::npos);
  EXPECT_NE(errorOf("map:\n  extent_m: [0, 0, 0, 1, 1]\n").find("expected 6 numbers"),
            std::string::npos);
  EXPECT_NE(errorOf("map:\n  extent_m: [0, 0, 0, 1, -1, 1]\n").find("on axis y"),
            std::string::npos);
  EXPECT_NE(errorOf("realtime:\n  enabled: true\n  keyframe_interval: 0\n"
                    "  keyframe_translation_m: 0\n  keyframe_rotation_deg: 0\n")
                .find("no frame would ever be segmented"),
            std::string::npos);
}

TEST(MapConfig, MalformedYamlNamesThePosition) {
  const std::string e = errorOf("map:\n  resolution_m: [0.05\n");
  EXPECT_NE(e.find("test.yaml:"), std::string::npos) << e;
  EXPECT_NE(e.find("invalid YAML"), std::string::npos) << e;
}

TEST(MapConfig, LoadNamesMissingFile) {
  auto c = loadMapConfig("/nonexistent/dir/config.yaml");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().message, "/nonexistent/dir/config.yaml: cannot open config file");
}

std::string readText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in) << path;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(MapConfig, ExampleConfigIsWrittenFromTheOptionTable) {
  const std::filesystem::path example =
      std::filesystem::path(SONOMAP_SOURCE_DIR) / "config" / "example.yaml";
  EXPECT_EQ(readText(example), mapConfigExampleYaml())
      << "config/example.yaml is out of date: build/apps/sonomap/sonomap config > "
         "config/example.yaml";
}

TEST(MapConfig, DocsTablesAreWrittenFromTheOptionTable) {
  const std::string doc =
      readText(std::filesystem::path(SONOMAP_SOURCE_DIR) / "docs" / "config.md");
  const std::string begin = "<!-- options: sonomap config --markdown -->\n";
  const std::string end = "<!-- end of options -->";
  const auto from = doc.find(begin);
  const auto to = doc.find(end);
  ASSERT_NE(from, std::string::npos) << "docs/config.md lacks the marker " << begin;
  ASSERT_NE(to, std::string::npos);
  EXPECT_EQ(doc.substr(from + begin.size(), to - from - begin.size()), mapOptionsMarkdown())
      << "docs/config.md's tables are out of date: paste `sonomap config --markdown` between "
         "the markers";
}

TEST(MapConfig, OptionNamesAndFlagsAreUnique) {
  std::set<std::string> names;
  std::set<std::string_view> flags;
  for (const MapOption& option : mapOptions()) {
    EXPECT_TRUE(names.insert(option.name()).second) << option.name();
    EXPECT_FALSE(option.description.empty()) << option.name();
    for (const std::string_view flag : {option.flag, option.off_flag}) {
      if (flag.empty()) continue;
      EXPECT_TRUE(flag.starts_with("--")) << flag;
      EXPECT_TRUE(flags.insert(flag).second) << flag;
    }
    EXPECT_EQ(findMapOption(option.section, option.key), &option);
  }
  EXPECT_EQ(findMapOption("map", "nope"), nullptr);
}

// A valid value of `option` other than its default, as YAML.
std::string otherValue(const MapOption& option) {
  const MapConfig defaults;
  if (const auto* choice = std::get_if<ChoiceField>(&option.access)) {
    for (const std::string& name : choice->names) {
      if (name != choice->get(defaults)) return name;
    }
  }
  if (std::holds_alternative<OptionField<bool>>(option.access)) {
    return option.yamlValue(defaults) == "true" ? "false" : "true";
  }
  if (std::holds_alternative<OptionField<std::string>>(option.access)) return "\"some text\"";
  if (std::holds_alternative<OptionField<std::vector<double>>>(option.access)) {
    return "[-1, -2, -3, 1.5, 2, 3]";
  }
  if (std::holds_alternative<OptionField<std::vector<std::size_t>>>(option.access)) return "[2, 9]";
  const double d = option.numberValue(defaults);
  for (const double v : {d + 1.0, d - 1.0, option.range.min, option.range.max}) {
    if (v != d && option.range.contains(v)) return fmt::format("{}", v);
  }
  ADD_FAILURE() << option.name() << ": no other valid value";
  return "";
}

// Each option's key reads into its own field, and the writer writes that field under the key:
// setting one option through YAML changes exactly its own line of the written config.
TEST(MapConfig, EveryOptionReadsAndWritesItsOwnField) {
  const std::string defaults = mapConfigToYaml(MapConfig{});
  std::size_t lines = 0;
  for (const char ch : defaults) lines += ch == '\n';
  for (const MapOption& option : mapOptions()) {
    const std::string value = otherValue(option);
    const std::string yaml = fmt::format("{}:\n  {}: {}\n", option.section, option.key, value);
    auto c = parse(yaml);
    ASSERT_TRUE(c) << c.error().message << "\n" << yaml;
    const std::string written = mapConfigToYaml(*c);
    std::istringstream a(defaults);
    std::istringstream b(written);
    std::vector<std::string> changed;
    for (std::string x, y; std::getline(a, x) && std::getline(b, y);) {
      if (x != y) changed.push_back(y);
    }
    ASSERT_EQ(changed.size(), 1u) << option.name() << "\n" << written;
    EXPECT_EQ(changed[0], fmt::format("  {}: {}", option.key, option.yamlValue(*c)))
        << option.name();
    auto back = parse(written);
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(mapConfigToYaml(*back), written) << option.name();
  }
  EXPECT_EQ(lines, mapOptions().size() + mapConfigSections().size());
}

TEST(MapConfig, RangesAreCheckedFromTheTable) {
  for (const MapOption& option : mapOptions()) {
    if (!option.isNumber()) continue;
    const OptionRange& r = option.range;
    for (const double outside : {r.min - 1.0, r.max + 1.0, r.min, r.max}) {
      if (!std::isfinite(outside) || r.contains(outside)) continue;
      auto c = parse(fmt::format("{}:\n  {}: {}\n", option.section, option.key, outside));
      ASSERT_FALSE(c) << option.name() << " = " << outside;
      EXPECT_NE(c.error().message.find(option.label() + " = "), std::string::npos)
          << c.error().message;
    }
  }
  const OptionRange open_min{.min = 0, .max = 1000, .min_exclusive = true};
  EXPECT_EQ(open_min.rule(), "in (0, 1000]");
  const OptionRange with_note{.min = 0, .note = "0: never"};
  EXPECT_EQ(with_note.rule(), ">= 0 (0: never)");
  EXPECT_EQ(OptionRange{.note = "<= 0: off"}.rule(), "finite (<= 0: off)");
  EXPECT_EQ(OptionRange{.note = "<= 0: off"}.hint(), "<= 0: off");
}

TEST(MapConfig, ExampleConfigInTheRepositoryParses) {
  const std::filesystem::path example =
      std::filesystem::path(SONOMAP_SOURCE_DIR) / "config" / "example.yaml";
  auto c = loadMapConfig(example);
  ASSERT_TRUE(c) << c.error().message;
  // The example documents the defaults: it must not drift from them.
  EXPECT_EQ(mapConfigToYaml(*c), mapConfigToYaml(MapConfig{}));
}

// Configs written before `map.rays` said `exact_rays: true / false`.
TEST(MapConfig, LegacyExactRaysKey) {
  auto c = parse("map:\n  exact_rays: true\n");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->map.rays, RayMode::kExact);
  c = parse("map:\n  exact_rays: false\n");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->map.rays, RayMode::kOctant);
  const std::string e = errorOf("map:\n  rays: voxel\n  exact_rays: true\n");
  EXPECT_NE(e.find("map.exact_rays and map.rays are both given"), std::string::npos) << e;
}

TEST(MapConfig, EveryNumberMustBeFinite) {
  // Flags (--max-range nan, --max-memory inf, ...) set the fields directly, without the YAML
  // reader's finiteness check: validate() must reject NaN and inf in every double.
  struct Field {
    const char* key;
    double* (*get)(MapConfig&);
  };
  const Field fields[] = {
      {"input.min_depth_m", [](MapConfig& c) { return &c.input.min_depth_m; }},
      {"input.max_depth_m", [](MapConfig& c) { return &c.input.max_depth_m; }},
      {"map.resolution_m", [](MapConfig& c) { return &c.map.resolution_m; }},
      {"map.max_range_m", [](MapConfig& c) { return &c.map.max_range_m; }},
      {"map.max_memory_mib", [](MapConfig& c) { return &c.map.max_memory_mib; }},
      {"perception.crf_gaussian_weight",
       [](MapConfig& c) { return &c.perception.crf_gaussian_weight; }},
      {"perception.crf_bilateral_weight",
       [](MapConfig& c) { return &c.perception.crf_bilateral_weight; }},
      {"perception.crf_bilateral_sxy_px",
       [](MapConfig& c) { return &c.perception.crf_bilateral_sxy_px; }},
      {"perception.crf_bilateral_srgb",
       [](MapConfig& c) { return &c.perception.crf_bilateral_srgb; }},
      {"perception.crf_position_weight",
       [](MapConfig& c) { return &c.perception.crf_position_weight; }},
      {"perception.crf_position_sxy_px",
       [](MapConfig& c) { return &c.perception.crf_position_sxy_px; }},
      {"perception.crf_position_sxyz_m",
       [](MapConfig& c) { return &c.perception.crf_position_sxyz_m; }},
      {"realtime.sensor_rate_hz", [](MapConfig& c) { return &c.realtime.sensor_rate_hz; }},
      {"realtime.keyframe_translation_m",
       [](MapConfig& c) { return &c.realtime.keyframe_translation_m; }},
      {"realtime.keyframe_rotation_deg",
       [](MapConfig& c) { return &c.realtime.keyframe_rotation_deg; }},
      {"output.view_azimuth_deg", [](MapConfig& c) { return &c.output.view_azimuth_deg; }},
      {"output.view_elevation_deg", [](MapConfig& c) { return &c.output.view_elevation_deg; }},
  };
  for (const Field& field : fields) {
    for (const double bad : {std::nan(""), HUGE_VAL, -HUGE_VAL}) {
      MapConfig c;
      *field.get(c) = bad;
      const Status s = c.validate();
      ASSERT_FALSE(s) << field.key << " = " << bad;
      EXPECT_EQ(s.error().message.rfind(field.key, 0), 0u) << s.error().message;
      EXPECT_NE(s.error().message.find("must be finite"), std::string::npos) << s.error().message;
    }
  }
  MapConfig c;
  c.map.max_range_m = std::nan("");
  EXPECT_EQ(c.validate().error().message,
            "map.max_range_m (--max-range) = nan: must be finite (<= 0: off)");
  c = MapConfig{};
  c.input.max_depth_m = HUGE_VAL;
  EXPECT_EQ(c.validate().error().message,
            "input.max_depth_m (--max-depth) = inf: must be finite and > 0");
  c = MapConfig{};
  c.input.min_depth_m = 2.0;
  c.input.max_depth_m = 1.5;
  EXPECT_EQ(c.validate().error().message,
            "input.max_depth_m (--max-depth) = 1.5: must be greater than input.min_depth_m (2)");
  c = MapConfig{};
  c.map.extent_m = {0, 0, 0, 1, HUGE_VAL, 1};
  EXPECT_EQ(c.validate().error().message, "map.extent_m: value inf (5 of 6) is not finite");
  c.map.extent_m = {-1, -1, -1, 1, 1, 1};
  EXPECT_TRUE(c.validate());
}

}  // namespace
}  // namespace sonomap::pipeline
