#pragma once
// Label accuracy against ground truth: confusion matrices for pixels, points and voxels, and the
// per-voxel ground truth of a mapped sequence (majority category of the ground-truth points
// that fell into each voxel).

#include <array>
#include <cstdint>
#include <string>
#include <unordered_map>

#include "sonomap/core/category.hpp"
#include "sonomap/core/error.hpp"
#include "sonomap/core/point_cloud.hpp"
#include "sonomap/map/voxel_map.hpp"

namespace sonomap::pipeline {

/// Counts [truth][prediction] over the 8 categories; prediction column 8 is "unknown" (no
/// label), which always counts as wrong. Truth 255 is never counted.
class ConfusionMatrix {
 public:
  static constexpr int kPredictions = kNumCategories + 1;
  static constexpr int kUnknownColumn = kNumCategories;

  void add(std::uint8_t truth, std::uint8_t prediction, std::uint64_t n = 1);
  void merge(const ConfusionMatrix& other);

  [[nodiscard]] std::uint64_t count(int truth, int prediction) const {
    return counts_[truth][prediction];
  }
  [[nodiscard]] std::uint64_t total() const;
  [[nodiscard]] std::uint64_t truthCount(int category) const;
  /// Correct / total; 0 when empty.
  [[nodiscard]] double accuracy() const;
  /// TP / (TP + FN) of a category; NaN when it never occurs in the truth.
  [[nodiscard]] double recall(int category) const;
  /// TP / (TP + FP + FN); NaN when it occurs neither in the truth nor in the predictions.
  [[nodiscard]] double iou(int category) const;
  /// Mean IoU over the categories that occur in the truth; 0 when empty.
  [[nodiscard]] double meanIoU() const;
  /// Text table: rows truth, columns prediction, with recall per row.
  [[nodiscard]] std::string table() const;

 private:
  std::array<std::array<std::uint64_t, kPredictions>, kNumCategories> counts_{};
};

/// Maps a predicted category to the one it is scored as (e.g. door -> wall for data sets whose
/// labels call doors wall); identity by default. 255 stays 255.
class ScoreAs {
 public:
  ScoreAs();
  /// Parses "door=wall" (names or ids). Errors name the text.
  [[nodiscard]] Status parseRule(const std::string& rule);
  void set(std::uint8_t predicted, std::uint8_t scored_as) { map_[predicted] = scored_as; }
  [[nodiscard]] std::uint8_t operator()(std::uint8_t predicted) const {
    return predicted < kNumCategories ? map_[predicted] : kUnknownLabel;
  }
  [[nodiscard]] std::string describe() const;  ///< "door=wall, ..." or "" for identity

 private:
  std::array<std::uint8_t, kNumCategories> map_{};
};

/// Ground-truth category histograms per voxel of a map's grid.
class VoxelTruth {
 public:
  explicit VoxelTruth(double resolution_m);

  /// Adds the ground truth of a world-frame cloud: `truth[i]` is point i's category (255: not
  /// labelled, counted as such). Non-finite points are skipped.
  void add(const PointCloud& cloud_W, const std::vector<std::uint8_t>& truth);

  /// Voxels with at least one point.
  [[nodiscard]] std::size_t voxels() const { return counts_.size(); }

  /// Scores every voxel with ground truth: truth = majority category of its points (lowest id on
  /// ties); voxels where unlabelled points outnumber the top category are not scored. Prediction =
  /// the map's material there (unknown where the map has none), after `score_as`.
  [[nodiscard]] ConfusionMatrix score(const map::VoxelMap& map, const ScoreAs& score_as) const;

 private:
  double inv_resolution_;
  std::unordered_map<map::VoxelKey, std::array<std::uint32_t, kNumCategories + 1>,
                     map::VoxelKeyHash>
      counts_;
};

/// How the materials of a map changed between two snapshots of one run (e.g. after frame 150 and
/// after frame 300): over the voxels occupied with a material in both.
struct MaterialChange {
  std::size_t compared = 0;     ///< voxels occupied with a known material in both maps
  std::size_t changed = 0;      ///< ... whose material differs
  std::size_t only_before = 0;  ///< occupied with a material in `before` only
  std::size_t only_after = 0;   ///< ... in `after` only
  [[nodiscard]] double changedFraction() const {
    return compared ? static_cast<double>(changed) / static_cast<double>(compared) : 0.0;
  }
};

/// Compares two maps voxel by voxel. Errors: different resolutions.
[[nodiscard]] Expected<MaterialChange> compareMaterials(const map::VoxelMap& before,
                                                        const map::VoxelMap& after);

}  // namespace sonomap::pipeline
