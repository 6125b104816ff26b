#include "sonomap/perception/model_manifest.hpp"

#include "sonomap/perception/ensemble_segmenter.hpp"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

namespace sonomap::perception {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Each reader returns an error naming the file and the field.
Expected<std::string> readString(const json& object, const char* key, const fs::path& path,
                                 const std::string& where, bool required,
                                 const std::string& fallback = {}) {
  const auto it = object.find(key);
  if (it == object.end()) {
    if (required) return makeError("{}: {}: missing \"{}\"", path.string(), where, key);
    return fallback;
  }
  if (!it->is_string()) {
    return makeError("{}: {}: \"{}\" must be a string", path.string(), where, key);
  }
  return it->get<std::string>();
}

Expected<double> readNumber(const json& object, const char* key, const fs::path& path,
                            const std::string& where, std::optional<double> fallback) {
  const auto it = object.find(key);
  if (it == object.end()) {
    if (!fallback) return makeError("{}: {}: missing \"{}\"", path.string(), where, key);
    return *fallback;
  }
  if (!it->is_number()) {
    return makeError("{}: {}: \"{}\" must be a number", path.string(), where, key);
  }
  return it->get<double>();
}

template <typename Enum>
Expected<Enum> readEnum(const json& object, const char* key, const fs::path& path,
                        const std::string& where,
                        const std::vector<std::pair<std::string, Enum>>& values, Enum fallback) {
  auto text = readString(object, key, path, where, false, values.front().first);
  if (!text) return text.error();
  for (const auto& [name, value] : values) {
    if (name == *text) return value;
  }
  std::string allowed;
  for (const auto& [name, value] : values) {
    if (!allowed.empty()) allowed += ", ";
    allowed += name;
  }
  (void)fallback;
  return makeError("{}: {}: \"{}\" is \"{}\"; expected one of {}", path.string(), where, key, *text,
                   allowed);
}

Expected<int> readPositiveInt(const json& object, const char* key, const fs::path& path,
                              const std::string& where) {
  auto value = readNumber(object, key, path, where, std::nullopt);
  if (!value) return value.error();
  if (*value < 1 || *value > 1e6 || *value != static_cast<double>(static_cast<int>(*value))) {
    return makeError("{}: {}: \"{}\" = {} must be a positive integer", path.string(), where, key,
                     *value);
  }
  return static_cast<int>(*value);
}

void appendIfDir(std::vector<fs::path>& dirs, const fs::path& dir) {
  std::error_code ec;
  if (dir.empty() || !fs::is_directory(dir, ec)) return;
  const fs::path canonical = fs::weakly_canonical(dir, ec);
  const fs::path& use = ec ? dir : canonical;
  if (std::find(dirs.begin(), dirs.end(), use) == dirs.end()) dirs.push_back(use);
}

fs::path resolveModelFile(const ModelManifest& manifest, const std::vector<fs::path>& search_dirs) {
  std::error_code ec;
  const fs::path file(manifest.file);
  std::vector<fs::path> candidates;
  if (file.is_absolute()) {
    candidates.push_back(file);
  } else {
    candidates.push_back(manifest.manifest_path.parent_path() / file);
    for (const auto& dir : search_dirs) candidates.push_back(dir / file);
  }
  for (const auto& candidate : candidates) {
    if (fs::is_regular_file(candidate, ec)) return candidate;
  }
  return {};
}

std::vector<fs::path> manifestDirs(const std::vector<fs::path>& search_dirs) {
  std::vector<fs::path> dirs;
  appendIfDir(dirs, dataDir() / "models");
  for (const auto& dir : search_dirs) appendIfDir(dirs, dir);
  return dirs;
}

}  // namespace

Expected<ModelManifest> loadModelManifest(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return makeError("{}: cannot open the model manifest", path.string());
  json root;
  try {
    root = json::parse(in);
  } catch (const json::exception& e) {
    return makeError("{}: not valid JSON: {}", path.string(), e.what());
  }
  if (!root.is_object())
    return makeError("{}: a model manifest must be a JSON object", path.string());

  ModelManifest m;
  m.manifest_path = path;
  const std::string top = "manifest";
  auto name = readString(root, "name", path, top, true);
  if (!name) return name.error();
  m.name = *name;
  if (m.name.empty()) return makeError("{}: \"name\" must not be empty", path.string());
  auto file = readString(root, "file", path, top, true);
  if (!file) return file.error();
  m.file = *file;
  if (m.file.empty()) return makeError("{}: \"file\" must not be empty", path.string());
  for (auto [key, target] : {std::pair{"description", &m.description},
                             std::pair{"licence", &m.licence}, std::pair{"source", &m.source}}) {
    auto v = readString(root, key, path, top, false);
    if (!v) return v.error();
    *target = *v;
  }

  const auto input_it = root.find("input");
  if (input_it == root.end() || !input_it->is_object()) {
    return makeError("{}: missing object \"input\"", path.string());
  }
  const json& input = *input_it;
  const std::string in_where = "input";
  auto input_name = readString(input, "name", path, in_where, false, m.input_name);
  if (!input_name) return input_name.error();
  m.input_name = *input_name;
  auto layout = readEnum<InputLayout>(input, "layout", path, in_where,
                                      {{"nhwc", InputLayout::kNhwc}, {"nchw", InputLayout::kNchw}},
                                      InputLayout::kNhwc);
  if (!layout) return layout.error();
  m.input_layout = *layout;
  auto width = readPositiveInt(input, "width", path, in_where);
  if (!width) return width.error();
  auto height = readPositiveInt(input, "height", path, in_where);
  if (!height) return height.error();
  m.input_width_px = *width;
  m.input_height_px = *height;
  auto order = readEnum<ColorOrder>(input, "color_order", path, in_where,
                                    {{"rgb", ColorOrder::kRgb}, {"bgr", ColorOrder::kBgr}},
                                    ColorOrder::kRgb);
  if (!order) return order.error();
  m.color_order = *order;
  if (const auto range = input.find("range"); range != input.end()) {
    if (!range->is_array() || range->size() != 2 || !(*range)[0].is_number() ||
        !(*range)[1].is_number()) {
      return makeError("{}: input: \"range\" must be [min, max] (the values of pixels 0 and 255)",
                       path.string());
    }
    m.input_min = (*range)[0].get<float>();
    m.input_max = (*range)[1].get<float>();
    if (!(m.input_max > m.input_min)) {
      return makeError("{}: input: \"range\" [{}, {}] must have max > min", path.string(),
                       m.input_min, m.input_max);
    }
  }
  auto resize = readEnum<ResizePolicy>(
      input, "resize", path, in_where,
      {{"stretch", ResizePolicy::kStretch}, {"letterbox", ResizePolicy::kLetterbox}},
      ResizePolicy::kStretch);
  if (!resize) return resize.error();
  m.resize = *resize;
  auto pad = readNumber(input, "pad_value", path, in_where, 127.5);
  if (!pad) return pad.error();
  m.pad_value = static_cast<float>(*pad);

  const auto output_it = root.find("output");
  if (output_it == root.end() || !output_it->is_object()) {
    return makeError("{}: missing object \"output\"", path.string());
  }
  const json& output = *output_it;
  const std::string out_where = "output";
  auto output_name = readString(output, "name", path, out_where, false);
  if (!output_name) return output_name.error();
  m.output_name = *output_name;
  auto kind = readEnum<OutputKind>(
      output, "kind", path, out_where,
      {{"scores", OutputKind::kScores}, {"labels", OutputKind::kLabels}}, OutputKind::kScores);
  if (!kind) return kind.error();
  m.output_kind = *kind;
  auto classes = readPositiveInt(output, "num_classes", path, out_where);
  if (!classes) return classes.error();
  m.num_classes = *classes;
  if (m.num_classes > 65535) {
    return makeError("{}: output: \"num_classes\" = {} is more than 65535", path.string(),
                     m.num_classes);
  }
  auto label_set = readString(output, "label_set", path, out_where, true);
  if (!label_set) return label_set.error();
  m.label_set = *label_set;
  auto temperature = readNumber(output, "softmax_temperature", path, out_where, 1.0);
  if (!temperature) return temperature.error();
  if (!(*temperature > 0.0) || *temperature > 1e6) {
    return makeError("{}: output: \"softmax_temperature\" = {} must be positive", path.string(),
                     *temperature);
  }
  m.softmax_temperature = static_cast<float>(*temperature);
  if (output.contains("stride")) {
    auto stride = readPositiveInt(output, "stride", path, out_where);
    if (!stride) return stride.error();
    if (*stride > 64 || m.input_width_px % *stride != 0 || m.input_height_px % *stride != 0) {
      return makeError(
          "{}: output: \"stride\" = {} must be at most 64 and divide the input size "
          "{}x{}",
          path.string(), *stride, m.input_width_px, m.input_height_px);
    }
    if (*stride > 1 && m.output_kind != OutputKind::kScores) {
      return makeError(
          "{}: output: \"stride\" = {} needs \"kind\": \"scores\" (class maps are "
          "not interpolated)",
          path.string(), *stride);
    }
    m.output_stride = *stride;
  }
  auto sampling = readEnum<OutputSampling>(
      output, "sampling", path, out_where,
      {{"asymmetric", OutputSampling::kAsymmetric}, {"half_pixel", OutputSampling::kHalfPixel}},
      OutputSampling::kAsymmetric);
  if (!sampling) return sampling.error();
  m.output_sampling = *sampling;
  return m;
}

fs::path userModelsDir() {
  if (const char* xdg = std::getenv("XDG_DATA_HOME"); xdg != nullptr && *xdg != '\0') {
    return fs::path(xdg) / "sonomap" / "models";
  }
  const char* home = std::getenv("HOME");
  return fs::path(home != nullptr && *home != '\0' ? home : ".") / ".local" / "share" / "sonomap" /
         "models";
}

/// "; $SONOMAP_MODELS names /x, which is not a directory" for each such entry: a mistyped path
/// is otherwise skipped without a word and the model reported missing.
std::string modelsEnvNote() {
  std::string note;
  const char* env = std::getenv("SONOMAP_MODELS");
  if (env == nullptr || *env == '\0') return note;
  std::stringstream list(env);
  std::string item;
  while (std::getline(list, item, ':')) {
    std::error_code ec;
    if (!item.empty() && !fs::is_directory(item, ec))
      note += fmt::format("; $SONOMAP_MODELS names {}, which is not a directory", item);
  }
  return note;
}

std::vector<fs::path> modelSearchDirs(const std::vector<fs::path>& extra_dirs) {
  std::vector<fs::path> dirs;
  for (const auto& dir : extra_dirs) appendIfDir(dirs, dir);
  if (const char* env = std::getenv("SONOMAP_MODELS"); env != nullptr && *env != '\0') {
    std::stringstream list(env);
    std::string item;
    while (std::getline(list, item, ':')) appendIfDir(dirs, item);
  }
  // data/ is <repo>/data, so <repo>/../shared/models.
  appendIfDir(dirs, dataDir().parent_path().parent_path() / "shared" / "models");
  return dirs;
}

std::vector<ModelInfo> findModels(const std::vector<fs::path>& extra_dirs,
                                  std::vector<Error>* problems) {
  const std::vector<fs::path> search_dirs = modelSearchDirs(extra_dirs);
  std::vector<ModelInfo> models;
  std::set<std::string> seen;
  for (const auto& dir : manifestDirs(search_dirs)) {
    std::vector<fs::path> files;
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      if (entry.path().extension() == ".json") files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());  // directory order is arbitrary
    for (const auto& file : files) {
      auto manifest = loadModelManifest(file);
      if (!manifest) {
        if (problems != nullptr) problems->push_back(manifest.error());
        continue;
      }
      if (!seen.insert(manifest->name).second) continue;
      ModelInfo info;
      info.model_path = resolveModelFile(*manifest, search_dirs);
      info.manifest = std::move(manifest).value();
      models.push_back(std::move(info));
    }
  }
  return models;
}

Expected<ModelInfo> resolveModel(const std::string& name_or_path,
                                 const std::vector<fs::path>& extra_dirs) {
  if (name_or_path.find('+') != std::string::npos) {
    // The syntax first, so "a+" is reported as such whether or not a is installed.
    std::vector<std::string> parts;
    for (std::size_t start = 0; start <= name_or_path.size();) {
      const std::size_t end = std::min(name_or_path.find('+', start), name_or_path.size());
      parts.push_back(name_or_path.substr(start, end - start));
      if (parts.back().empty()) {
        return makeError("--model \"{}\": an empty ensemble member", name_or_path);
      }
      start = end + 1;
    }
    std::vector<ModelInfo> members;
    for (const std::string& part : parts) {
      auto member = resolveModel(part, extra_dirs);
      if (!member) return member.error();
      members.push_back(std::move(member).value());
    }
    return ensembleModelInfo(std::move(members));
  }
  std::error_code ec;
  const fs::path as_path(name_or_path);
  if (as_path.extension() == ".json") {
    auto manifest = loadModelManifest(as_path);
    if (!manifest) return manifest.error();
    ModelInfo info;
    info.model_path = resolveModelFile(*manifest, modelSearchDirs(extra_dirs));
    info.manifest = std::move(manifest).value();
    if (!info.available()) {
      return makeError(
          "{}: model file \"{}\" not found beside the manifest or in the model "
          "search directories",
          as_path.string(), info.manifest.file);
    }
    return info;
  }
  const bool looks_like_path =
      name_or_path.find('/') != std::string::npos || as_path.has_extension();
  if (looks_like_path) {
    if (!fs::is_regular_file(as_path, ec)) {
      return makeError("{}: model file not found", name_or_path);
    }
    std::vector<fs::path> dirs = extra_dirs;
    dirs.push_back(as_path.parent_path());
    for (auto& info : findModels(dirs)) {
      if (fs::path(info.manifest.file).filename() == as_path.filename()) {
        info.model_path = as_path;
        return std::move(info);
      }
    }
    return makeError(
        "{}: no model manifest describes a file named \"{}\"; write one (see "
        "docs/perception.md) and pass it with --model <manifest>.json",
        name_or_path, as_path.filename().string());
  }
  std::vector<ModelInfo> models = findModels(extra_dirs);
  std::string known;
  for (auto& info : models) {
    if (info.manifest.name == name_or_path) {
      if (!info.available()) {
        std::string dirs;
        for (const auto& dir : modelSearchDirs(extra_dirs)) {
          dirs += ' ';
          dirs += dir.string();
        }
        return makeError(
            "model \"{}\" ({}): model file \"{}\" not found beside the manifest or "
            "in the search directories:{} (set SONOMAP_MODELS){}",
            name_or_path, info.manifest.manifest_path.string(), info.manifest.file,
            dirs.empty() ? " (none exist)" : dirs, modelsEnvNote());
      }
      return std::move(info);
    }
    if (!known.empty()) known += ", ";
    known += info.manifest.name;
  }
  return makeError("unknown model \"{}\"; known models: {}{}", name_or_path,
                   known.empty() ? "(none)" : known, modelsEnvNote());
}

}  // namespace sonomap::perception
