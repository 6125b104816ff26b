// Model manifests: the repo's files, lookup by name / manifest / model file, and bad manifests.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "sonomap/perception/model_manifest.hpp"
#include "support/shared_data.hpp"

namespace sonomap::perception {
namespace {

namespace fs = std::filesystem;

class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : path_(fs::temp_directory_path() / ("sonomap_manifest_test_" + name)) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  const fs::path& path() const { return path_; }
  fs::path write(const std::string& file, const std::string& text) const {
    std::ofstream(path_ / file) << text;
    return path_ / file;
  }

 private:
  fs::path path_;
};

const char* kValid = R"({
  "name": "tiny", "file": "tiny.onnx", "description": "test model",
  "input": {"width": 64, "height": 48, "layout": "nchw", "color_order": "bgr", "range": [-1, 1],
            "resize": "letterbox", "pad_value": 0},
  "output": {"kind": "labels", "num_classes": 5, "label_set": "ade20k"}
})";

TEST(ModelManifest, ParsesEveryField) {
  TempDir dir("parse");
  auto m = loadModelManifest(dir.write("tiny.json", kValid));
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->name, "tiny");
  EXPECT_EQ(m->input_name, "input_nhwc");  // default
  EXPECT_EQ(m->input_layout, InputLayout::kNchw);
  EXPECT_EQ(m->input_width_px, 64);
  EXPECT_EQ(m->input_height_px, 48);
  EXPECT_EQ(m->color_order, ColorOrder::kBgr);
  EXPECT_FLOAT_EQ(m->input_min, -1.0f);
  EXPECT_FLOAT_EQ(m->input_max, 1.0f);
  EXPECT_EQ(m->resize, ResizePolicy::kLetterbox);
  EXPECT_FLOAT_EQ(m->pad_value, 0.0f);
  EXPECT_EQ(m->output_kind, OutputKind::kLabels);
  EXPECT_EQ(m->num_classes, 5);
  EXPECT_EQ(m->label_set, "ade20k");
}

TEST(ModelManifest, RepoManifestsDescribeTheSharedModels) {
  std::vector<Error> problems;
  const auto models = findModels({}, &problems);
  EXPECT_TRUE(problems.empty()) << problems.front().message;
  std::vector<std::string> names;
  for (const auto& m : models) names.push_back(m.manifest.name);
  for (const char* expected : {"mosaic_r3_scores", "mosaic_r3_labels",
                               "deeplabv3_mnv2_ade32_scores", "deeplabv3_mnv2_ade32_labels",
                               "deeplabv3_mnv2_ade150_scores", "deeplabv3_mnv2_ade150_labels"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
  }
  for (const auto& m : models) {
    EXPECT_FALSE(m.manifest.description.empty()) << m.manifest.name;
    EXPECT_FALSE(m.manifest.licence.empty()) << m.manifest.name;
    EXPECT_EQ(m.manifest.label_set, "ade20k");
    EXPECT_EQ(m.manifest.num_classes,
              m.manifest.name.find("ade150") != std::string::npos ? 151 : 32);
  }
}

TEST(ModelManifest, SharedModelsAreFoundByNameByManifestAndByFile) {
  SONOMAP_REQUIRE_SHARED(models_dir, "models");
  auto by_name = resolveModel(kDefaultModelName);
  ASSERT_TRUE(by_name) << by_name.error().message;
  EXPECT_EQ(by_name->model_path.filename(), "mosaic_r3_scores.onnx");
  EXPECT_EQ(fs::weakly_canonical(by_name->model_path),
            fs::weakly_canonical(models_dir / "mosaic_r3_scores.onnx"));
  auto by_manifest =
      resolveModel((test::projectDataDir() / "models" / "mosaic_r3_labels.json").string());
  ASSERT_TRUE(by_manifest) << by_manifest.error().message;
  EXPECT_EQ(by_manifest->manifest.output_kind, OutputKind::kLabels);
  auto by_file = resolveModel((models_dir / "deeplabv3_mnv2_ade150_scores.onnx").string());
  ASSERT_TRUE(by_file) << by_file.error().message;
  EXPECT_EQ(by_file->manifest.name, "deeplabv3_mnv2_ade150_scores");
  EXPECT_EQ(by_file->manifest.input_width_px, 513);
}

TEST(ModelManifest, ExtraDirectoryManifestAndModelAreFound) {
  TempDir dir("extra");
  dir.write("tiny.json", kValid);
  auto missing_model = resolveModel("tiny", {dir.path()});
  ASSERT_FALSE(missing_model);
  EXPECT_NE(missing_model.error().message.find("\"tiny.onnx\" not found"), std::string::npos)
      << missing_model.error().message;
  dir.write("tiny.onnx", "not really a model");
  auto found = resolveModel("tiny", {dir.path()});
  ASSERT_TRUE(found) << found.error().message;
  EXPECT_EQ(found->model_path, dir.path() / "tiny.onnx");
  // $SONOMAP_MODELS is searched too.
  ::setenv("SONOMAP_MODELS", dir.path().c_str(), 1);
  EXPECT_TRUE(resolveModel("tiny"));
  ::unsetenv("SONOMAP_MODELS");
}

TEST(ModelManifest, UnknownNamesAndBadManifestsAreClearErrors) {
  auto unknown = resolveModel("no_such_model");
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().message.find("unknown model \"no_such_model\"; known models:"),
            std::string::npos);
  EXPECT_NE(unknown.error().message.find("mosaic_r3_scores"), std::string::npos);
  auto no_file = resolveModel("/nonexistent/model.onnx");
  ASSERT_FALSE(no_file);
  EXPECT_NE(no_file.error().message.find("/nonexistent/model.onnx: model file not found"),
            std::string::npos);

  TempDir dir("bad");
  dir.write("stray.onnx", "x");
  auto undescribed = resolveModel((dir.path() / "stray.onnx").string());
  ASSERT_FALSE(undescribed);
  EXPECT_NE(undescribed.error().message.find("no model manifest describes"), std::string::npos);

  struct Case {
    std::string text;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"{", "not valid JSON"},
      {"[]", "must be a JSON object"},
      {R"({"file": "a.onnx"})", "missing \"name\""},
      {R"({"name": "a", "file": "a.onnx", "output": {}})", "missing object \"input\""},
      {R"({"name": "a", "file": "a.onnx", "input": {"width": 0, "height": 4}, "output": {}})",
       "\"width\" = 0 must be a positive integer"},
      {R"({"name": "a", "file": "a.onnx", "input": {"width": 4, "height": 4, "layout": "hwc"},
          "output": {}})",
       "\"layout\" is \"hwc\"; expected one of nhwc, nchw"},
      {R"({"name": "a", "file": "a.onnx", "input": {"width": 4, "height": 4, "range": [1, 1]},
          "output": {}})",
       "must have max > min"},
      {R"({"name": "a", "file": "a.onnx", "input": {"width": 4, "height": 4},
          "output": {"kind": "logits", "num_classes": 3, "label_set": "x"}})",
       "\"kind\" is \"logits\""},
      {R"({"name": "a", "file": "a.onnx", "input": {"width": 4, "height": 4},
          "output": {"kind": "scores", "num_classes": 3}})",
       "output: missing \"label_set\""},
      {R"({"name": "a", "file": "a.onnx", "input": {"width": 12, "height": 8},
          "output": {"kind": "scores", "num_classes": 3, "label_set": "x", "stride": 3}})",
       "\"stride\" = 3 must be at most 64 and divide the input size 12x8"},
      {R"({"name": "a", "file": "a.onnx", "input": {"width": 8, "height": 8},
          "output": {"kind": "labels", "num_classes": 3, "label_set": "x", "stride": 4}})",
       "\"stride\" = 4 needs \"kind\": \"scores\""},
      {R"({"name": "a", "file": "a.onnx", "input": {"width": 8, "height": 8},
          "output": {"kind": "scores", "num_classes": 3, "label_set": "x", "stride": 0}})",
       "\"stride\" = 0 must be a positive integer"},
      {R"({"name": "a", "file": "a.onnx", "input": {"width": 8, "height": 8},
          "output": {"kind": "scores", "num_classes": 3, "label_set": "x", "stride": 4,
                     "sampling": "centre"}})",
       "\"sampling\" is \"centre\"; expected one of asymmetric, half_pixel"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const fs::path path = dir.write("case" + std::to_string(i) + ".json", cases[i].text);
    auto m = loadModelManifest(path);
    ASSERT_FALSE(m) << cases[i].text;
    EXPECT_NE(m.error().message.find(path.string()), std::string::npos) << m.error().message;
    EXPECT_NE(m.error().message.find(cases[i].expected), std::string::npos) << m.error().message;
  }
  // findModels skips the broken manifests of a search directory and reports each.
  std::vector<Error> problems;
  const auto models = findModels({dir.path()}, &problems);
  EXPECT_EQ(problems.size(), cases.size());
  EXPECT_FALSE(models.empty());
}

}  // namespace
}  // namespace sonomap::perception
