#pragma once
// Per-voxel histogram of acoustic-category labels (paper Sec. III-C). Bins 0..7 are the categories
// of core/category.hpp, bin 8 counts points labelled unknown (255).

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>

#include "sonomap/core/category.hpp"

namespace sonomap::map {

class MaterialHistogram {
 public:
  static constexpr int kBins = kNumCategories + 1;
  static constexpr int kUnknownBin = kNumCategories;
  /// 8-bit counts (16-bit before map file version 2): the histogram is 9 bytes of a voxel's 16.
  using Count = std::uint8_t;

  /// Adds `weight` observations of `label` (0..7, anything else counts as unknown). When a bin
  /// would overflow, every bin is halved first: counts never wrap and their ratios are kept, and
  /// the material follows the most recent few hundred observations of a voxel.
  void add(std::uint8_t label, std::uint8_t weight = 1) {
    const int bin = label < kNumCategories ? label : kUnknownBin;
    while (counts_[bin] > std::numeric_limits<Count>::max() - weight) {
      for (auto& c : counts_) c = static_cast<Count>(c >> 1);
    }
    counts_[bin] = static_cast<Count>(counts_[bin] + weight);
  }

  [[nodiscard]] Count count(int bin) const { return counts_[bin]; }
  [[nodiscard]] const std::array<Count, kBins>& counts() const { return counts_; }
  void setCounts(const std::array<Count, kBins>& counts) { counts_ = counts; }

  /// All observations, unknown included.
  [[nodiscard]] std::uint32_t total() const {
    std::uint32_t sum = 0;
    for (Count c : counts_) sum += c;
    return sum;
  }

  /// The voxel's material: the category with the most observations. Tie rule: the lower category
  /// id wins (deterministic, independent of insertion order). Unknown observations never win;
  /// with no known observation the result is 255.
  [[nodiscard]] std::uint8_t material() const {
    int best = -1;
    Count best_count = 0;
    for (int i = 0; i < kNumCategories; ++i) {
      if (counts_[i] > best_count) {
        best = i;
        best_count = counts_[i];
      }
    }
    return best < 0 ? kUnknownLabel : static_cast<std::uint8_t>(best);
  }

  /// Top known count / all observations (unknown included); 0 without observations.
  [[nodiscard]] float confidence() const {
    const std::uint32_t sum = total();
    const std::uint8_t m = material();
    if (sum == 0 || m == kUnknownLabel) return 0.0f;
    return static_cast<float>(counts_[m]) / static_cast<float>(sum);
  }

  friend bool operator==(const MaterialHistogram&, const MaterialHistogram&) = default;

 private:
  std::array<Count, kBins> counts_{};
};

}  // namespace sonomap::map
