#include "sonomap/pipeline/label_evaluation.hpp"

#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace sonomap::pipeline {

void ConfusionMatrix::add(std::uint8_t truth, std::uint8_t prediction, std::uint64_t n) {
  if (truth >= kNumCategories) return;
  const int column = prediction < kNumCategories ? prediction : kUnknownColumn;
  counts_[truth][column] += n;
}

void ConfusionMatrix::merge(const ConfusionMatrix& other) {
  for (int t = 0; t < kNumCategories; ++t) {
    for (int p = 0; p < kPredictions; ++p) counts_[t][p] += other.counts_[t][p];
  }
}

std::uint64_t ConfusionMatrix::total() const {
  std::uint64_t sum = 0;
  for (const auto& row : counts_) {
    for (const std::uint64_t c : row) sum += c;
  }
  return sum;
}

std::uint64_t ConfusionMatrix::truthCount(int category) const {
  std::uint64_t sum = 0;
  for (const std::uint64_t c : counts_[category]) sum += c;
  return sum;
}

double ConfusionMatrix::accuracy() const {
  const std::uint64_t n = total();
  if (n == 0) return 0.0;
  std::uint64_t correct = 0;
  for (int c = 0; c < kNumCategories; ++c) correct += counts_[c][c];
  return static_cast<double>(correct) / static_cast<double>(n);
}

double ConfusionMatrix::recall(int category) const {
  const std::uint64_t n = truthCount(category);
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  return static_cast<double>(counts_[category][category]) / static_cast<double>(n);
}

double ConfusionMatrix::iou(int category) const {
  std::uint64_t predicted = 0;
  for (int t = 0; t < kNumCategories; ++t) predicted += counts_[t][category];
  const std::uint64_t tp = counts_[category][category];
  const std::uint64_t uni = truthCount(category) + predicted - tp;
  if (uni == 0) return std::numeric_limits<double>::quiet_NaN();
  return static_cast<double>(tp) / static_cast<double>(uni);
}

double ConfusionMatrix::meanIoU() const {
  double sum = 0.0;
  int n = 0;
  for (int c = 0; c < kNumCategories; ++c) {
    if (truthCount(c) == 0) continue;
    sum += iou(c);
    ++n;
  }
  return n > 0 ? sum / n : 0.0;
}

std::string ConfusionMatrix::table() const {
  std::string out = fmt::format("{:>12} |", "truth \\ pred");
  for (int p = 0; p < kPredictions; ++p) {
    out += fmt::format(" {:>8.8}", p < kNumCategories ? kCategoryNames[p] : "unknown");
  }
  out += " | recall    IoU\n";
  for (int t = 0; t < kNumCategories; ++t) {
    if (truthCount(t) == 0) continue;
    out += fmt::format("{:>12} |", kCategoryNames[t]);
    for (int p = 0; p < kPredictions; ++p) out += fmt::format(" {:>8}", counts_[t][p]);
    out += fmt::format(" | {:5.1f}% {:6.3f}\n", 100.0 * recall(t), iou(t));
  }
  return out;
}

ScoreAs::ScoreAs() {
  for (int c = 0; c < kNumCategories; ++c) map_[c] = static_cast<std::uint8_t>(c);
}

Status ScoreAs::parseRule(const std::string& rule) {
  const auto eq = rule.find('=');
  const auto parse = [](const std::string& text) -> std::optional<std::uint8_t> {
    if (auto named = categoryFromName(text); named && *named < kNumCategories) return named;
    if (text.size() == 1 && text[0] >= '0' && text[0] < '0' + kNumCategories) {
      return static_cast<std::uint8_t>(text[0] - '0');
    }
    return std::nullopt;
  };
  if (eq == std::string::npos) {
    return makeError("--score-as '{}': expected PREDICTED=SCORED, e.g. door=wall", rule);
  }
  const auto from = parse(rule.substr(0, eq));
  const auto to = parse(rule.substr(eq + 1));
  if (!from || !to) {
    return makeError(
        "--score-as '{}': categories are wall, floor, ceiling, window, door, "
        "furniture, electronics, chair (or 0-7)",
        rule);
  }
  map_[*from] = *to;
  return {};
}

std::string ScoreAs::describe() const {
  std::string out;
  for (int c = 0; c < kNumCategories; ++c) {
    if (map_[c] == c) continue;
    out +=
        fmt::format("{}{}={}", out.empty() ? "" : ", ", kCategoryNames[c], kCategoryNames[map_[c]]);
  }
  return out;
}

VoxelTruth::VoxelTruth(double resolution_m) : inv_resolution_(1.0 / resolution_m) {}

void VoxelTruth::add(const PointCloud& cloud_W, const std::vector<std::uint8_t>& truth) {
  const std::size_t n = std::min(cloud_W.points.size(), truth.size());
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = cloud_W.points[i];
    if (!p.allFinite() || !map::hasVoxelKey(p, inv_resolution_)) continue;
    ++counts_[map::pointToKey(p, inv_resolution_)][std::min<int>(truth[i], kNumCategories)];
  }
}

ConfusionMatrix VoxelTruth::score(const map::VoxelMap& map, const ScoreAs& score_as) const {
  ConfusionMatrix confusion;
  for (const auto& [key, counts] : counts_) {
    int truth = 0;
    for (int c = 1; c < kNumCategories; ++c) {
      if (counts[c] > counts[truth]) truth = c;
    }
    // A voxel whose points are mostly unlabelled has no ground truth.
    if (counts[kNumCategories] > counts[truth]) continue;
    const auto voxel = map.voxel(key);
    const std::uint8_t predicted = voxel ? voxel->material() : kUnknownLabel;
    confusion.add(static_cast<std::uint8_t>(truth), score_as(predicted));
  }
  return confusion;
}

Expected<MaterialChange> compareMaterials(const map::VoxelMap& before, const map::VoxelMap& after) {
  if (before.resolution_m() != after.resolution_m()) {
    return makeError("the maps have different resolutions ({} m and {} m)", before.resolution_m(),
                     after.resolution_m());
  }
  MaterialChange change;
  before.forEachOccupied([&](const map::VoxelView& v) {
    if (v.material() == kUnknownLabel) return;
    const auto other = after.voxel(v.key);
    if (!other || !after.model().occupied(other->log_odds) || other->material() == kUnknownLabel) {
      ++change.only_before;
      return;
    }
    ++change.compared;
    if (other->material() != v.material()) ++change.changed;
  });
  after.forEachOccupied([&](const map::VoxelView& v) {
    if (v.material() == kUnknownLabel) return;
    const auto other = before.voxel(v.key);
    if (!other || !before.model().occupied(other->log_odds) || other->material() == kUnknownLabel) {
      ++change.only_after;
    }
  });
  return change;
}

}  // namespace sonomap::pipeline
