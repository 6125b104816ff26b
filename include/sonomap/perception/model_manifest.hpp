#pragma once
// A model manifest (JSON, data/models/*.json) says how to feed a segmentation network and how to
// read its output, so that a user can add a model without recompiling. Manifests are read from
// the repo's data/models/ and from every model search directory; see docs/perception.md.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "sonomap/core/data_dir.hpp"
#include "sonomap/core/error.hpp"

namespace sonomap::perception {

enum class InputLayout { kNhwc, kNchw };
enum class ColorOrder { kRgb, kBgr };
/// How an image is brought to the network's input size.
enum class ResizePolicy {
  kStretch,    ///< resize to width x height regardless of aspect ratio
  kLetterbox,  ///< DeepLab style: long side to the input size, top-left, pad with pad_value
};
/// Where a strided output's pixels sit on the input (the sampling of the network's own final
/// upsampling, which sonomap replaces): output x at input stride * x (TFLite "asymmetric"), or at
/// stride * (x + 0.5) - 0.5 ("half_pixel", TFLite half_pixel_centers).
enum class OutputSampling {
  kAsymmetric,
  kHalfPixel,
};
enum class OutputKind {
  kScores,  ///< [1, C, H, W] per-class scores (logits), softmax gives probabilities
  kLabels,  ///< [1, H, W] (or [1, 1, H, W]) class indices stored as floats
};

struct ModelManifest {
  std::string name;         ///< unique, used with --model
  std::string file;         ///< model file name (or path relative to the manifest)
  std::string description;  ///< one line for `sonomap models list`
  std::string licence;
  std::string source;  ///< where the weights come from
  std::string input_name = "input_nhwc";
  InputLayout input_layout = InputLayout::kNhwc;
  int input_width_px = 0;
  int input_height_px = 0;
  ColorOrder color_order = ColorOrder::kRgb;
  float input_min = 0.0f;    ///< pixel value 0 maps to this ...
  float input_max = 255.0f;  ///< ... and 255 to this
  ResizePolicy resize = ResizePolicy::kStretch;
  float pad_value = 127.5f;  ///< letterbox padding, in input units
  std::string output_name;   ///< empty: the network's only output
  OutputKind output_kind = OutputKind::kScores;
  int num_classes = 0;
  std::string label_set;             ///< label mapping data/labels/<label_set>_to_acoustic.csv
  float softmax_temperature = 1.0f;  ///< scores are divided by this before the softmax
  /// Scores at 1/stride of the input resolution (a graph without its final upsampling): output
  /// pixel (x, y) is input pixel (stride x, stride y), as TFLite's "asymmetric" resize samples.
  int output_stride = 1;
  OutputSampling output_sampling = OutputSampling::kAsymmetric;  ///< with output_stride > 1
  std::filesystem::path manifest_path;  ///< where it was read from (for error messages)
};

/// A manifest and where its model file is (if found).
struct ModelInfo {
  ModelManifest manifest;
  std::filesystem::path model_path;  ///< resolved model file; empty if not found
  /// An ensemble's members (`--model a+b`, ensemble_segmenter.hpp); empty for one network.
  std::vector<ModelInfo> members;
  [[nodiscard]] bool available() const { return !model_path.empty(); }
};

/// Parses and validates one manifest file; errors name the file and the field.
[[nodiscard]] Expected<ModelManifest> loadModelManifest(const std::filesystem::path& path);

/// Where `sonomap models fetch` installs networks: $XDG_DATA_HOME/sonomap/models, else
/// ~/.local/share/sonomap/models. Callers add it to the search directories (the CLI and the
/// Python module do).
[[nodiscard]] std::filesystem::path userModelsDir();

/// The data folder (sonomap/core/data_dir.hpp), also reachable as perception::dataDir().
using ::sonomap::dataDir;

/// Directories searched for model files, in order: `extra_dirs`, $SONOMAP_MODELS (':'-separated),
/// then ../shared/models relative to the repo. Only existing directories are returned.
[[nodiscard]] std::vector<std::filesystem::path> modelSearchDirs(
    const std::vector<std::filesystem::path>& extra_dirs = {});

/// Every manifest found in data/models/ and in the search directories (a name seen earlier wins),
/// with its model file resolved: the manifest's own directory first, then the search
/// directories. Unreadable manifests are skipped and reported in `problems` if given.
[[nodiscard]] std::vector<ModelInfo> findModels(
    const std::vector<std::filesystem::path>& extra_dirs = {},
    std::vector<Error>* problems = nullptr);

/// Resolves --model: a manifest name, a manifest .json path, or a model file path whose file name
/// a known manifest names; "a+b" is the ensemble of a and b (ensemble_segmenter.hpp). Errors:
/// unknown name (listing the known ones), model file missing, members that cannot be averaged.
[[nodiscard]] Expected<ModelInfo> resolveModel(
    const std::string& name_or_path, const std::vector<std::filesystem::path>& extra_dirs = {});

/// The default model: MOSAIC R3 (the most accurate of the networks on the NYUv2 dev frames,
/// docs/evaluation.md), its scores taken at stride 4 before the graph's final upsampling
/// (data/models/mosaic_r3_s4_scores.json): the same labels as mosaic_r3_scores, 50 ms faster.
inline constexpr const char* kDefaultModelName = "mosaic_r3_s4_scores";

}  // namespace sonomap::perception
