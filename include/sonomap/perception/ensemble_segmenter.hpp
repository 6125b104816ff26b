#pragma once
// Several segmentation networks as one: `--model a+b` averages the class probabilities of the
// members (equal weights) on the finest member's output grid. The members must share the label
// set, the class count, the input size and the resize policy, so their outputs cover the image
// the same way; each keeps its own input normalisation, stride and softmax temperature.
#include <memory>
#include <vector>

#include "sonomap/core/error.hpp"
#include "sonomap/perception/model_manifest.hpp"
#include "sonomap/perception/segmenter.hpp"

namespace sonomap::perception {

/// The ModelInfo of the ensemble of `members` (at least two, score outputs): a manifest named
/// "a+b" with the shared label set, classes and input, the stride and sampling of the finest
/// member, softmax temperature 1 (the ensemble's scores are log-probabilities). Errors name the
/// member and the field that differ.
[[nodiscard]] Expected<ModelInfo> ensembleModelInfo(std::vector<ModelInfo> members);

/// Equal-weight mean of the softmax probabilities of `outputs` (scores, one per member, softmax
/// temperature `temperatures[i]`), each resampled bilinearly onto the grid of the output with
/// the smallest stride (where its pixels sit on the network input: ClassOutput::stride and
/// half_pixel). The result's scores are log(mean probability) and its labels their argmax; its
/// grid, content and sampling are the finest output's. Errors: fewer than one output, class
/// counts that differ, label outputs, content sizes that differ.
[[nodiscard]] Expected<ClassOutput> averageClassProbabilities(
    const std::vector<ClassOutput>& outputs, const std::vector<float>& temperatures);

/// The segmenter of an ensemble ModelInfo (ModelInfo::members): loads every member with
/// createOnnxSegmenter and runs them one after the other on each image.
[[nodiscard]] Expected<std::unique_ptr<Segmenter>> createEnsembleSegmenter(
    const ModelInfo& info, const OnnxSegmenterOptions& options = {});

}  // namespace sonomap::perception
