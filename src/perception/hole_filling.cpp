#include "sonomap/perception/hole_filling.hpp"

#include <algorithm>
#include <cassert>
#include <vector>

namespace sonomap::perception {

int fillHoles(Image<Rgb8>& color, Image<std::uint8_t>& state, const HoleFillOptions& options) {
  assert(color.width() == state.width() && color.height() == state.height());
  const int width = color.width();
  const int height = color.height();
  const int min_neighbours = std::clamp(options.min_valid_neighbours, 1, 8);
  const auto empty = static_cast<std::uint8_t>(PixelState::kEmpty);
  const auto filled = static_cast<std::uint8_t>(PixelState::kFilled);

  // Only empty pixels are ever candidates; keep their list and shrink it pass by pass, so a pass
  // costs O(remaining holes) rather than O(image).
  std::vector<int> holes;
  for (int i = 0; i < width * height; ++i) {
    if (state[static_cast<std::size_t>(i)] == empty) holes.push_back(i);
  }
  struct Fill {
    int pixel;
    Rgb8 color;
  };
  std::vector<Fill> fills;
  int total = 0;
  for (int pass = 0; pass < options.max_radius_px && !holes.empty(); ++pass) {
    fills.clear();
    std::size_t keep = 0;
    for (const int pixel : holes) {
      const int x = pixel % width;
      const int y = pixel / width;
      int sum_r = 0, sum_g = 0, sum_b = 0, count = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        const int ny = y + dy;
        if (ny < 0 || ny >= height) continue;
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx;
          if ((dx == 0 && dy == 0) || nx < 0 || nx >= width) continue;
          if (state(nx, ny) == empty) continue;
          const Rgb8 c = color(nx, ny);
          sum_r += c.r;
          sum_g += c.g;
          sum_b += c.b;
          ++count;
        }
      }
      if (count >= min_neighbours) {
        // Rounded mean.
        fills.push_back({pixel, Rgb8{static_cast<std::uint8_t>((sum_r + count / 2) / count),
                                     static_cast<std::uint8_t>((sum_g + count / 2) / count),
                                     static_cast<std::uint8_t>((sum_b + count / 2) / count)}});
      } else {
        holes[keep++] = pixel;
      }
    }
    holes.resize(keep);
    if (fills.empty()) break;
    // Applied after the pass: the pass read only the state at its start.
    for (const Fill& f : fills) {
      color[static_cast<std::size_t>(f.pixel)] = f.color;
      state[static_cast<std::size_t>(f.pixel)] = filled;
    }
    total += static_cast<int>(fills.size());
  }
  if (options.fill_remaining && !holes.empty()) total += fillRemainingHoles(color, state);
  return total;
}

int fillRemainingHoles(Image<Rgb8>& color, Image<std::uint8_t>& state) {
  assert(color.width() == state.width() && color.height() == state.height());
  const auto empty = static_cast<std::uint8_t>(PixelState::kEmpty);
  // Level 0: colour sums and weights of the valid pixels; each coarser level sums 2x2 cells.
  struct Level {
    int w = 0, h = 0;
    std::vector<float> r, g, b, weight;
  };
  std::vector<Level> levels;
  levels.reserve(34);  // at most ceil(log2(2^31)) + 2 levels: references stay valid
  levels.emplace_back();
  Level& base = levels[0];
  base.w = color.width();
  base.h = color.height();
  const std::size_t n = color.size();
  base.r.assign(n, 0.0f);
  base.g.assign(n, 0.0f);
  base.b.assign(n, 0.0f);
  base.weight.assign(n, 0.0f);
  bool any_valid = false;
  for (std::size_t i = 0; i < n; ++i) {
    if (state[i] == empty) continue;
    base.r[i] = color[i].r;
    base.g[i] = color[i].g;
    base.b[i] = color[i].b;
    base.weight[i] = 1.0f;
    any_valid = true;
  }
  if (!any_valid) return 0;
  while (levels.back().w > 1 || levels.back().h > 1) {
    const Level& fine = levels.back();
    Level coarse;
    coarse.w = (fine.w + 1) / 2;
    coarse.h = (fine.h + 1) / 2;
    const std::size_t m = static_cast<std::size_t>(coarse.w) * coarse.h;
    coarse.r.assign(m, 0.0f);
    coarse.g.assign(m, 0.0f);
    coarse.b.assign(m, 0.0f);
    coarse.weight.assign(m, 0.0f);
    for (int y = 0; y < fine.h; ++y) {
      for (int x = 0; x < fine.w; ++x) {
        const std::size_t f = static_cast<std::size_t>(y) * fine.w + x;
        const std::size_t c = static_cast<std::size_t>(y / 2) * coarse.w + x / 2;
        coarse.r[c] += fine.r[f];
        coarse.g[c] += fine.g[f];
        coarse.b[c] += fine.b[f];
        coarse.weight[c] += fine.weight[f];
      }
    }
    levels.push_back(std::move(coarse));
  }
  // Pull: an empty cell takes its parent's mean, from the coarsest level down, so every hole
  // gets the colour of the nearest scale that has data.
  for (std::size_t l = levels.size() - 1; l-- > 0;) {
    Level& fine = levels[l];
    const Level& coarse = levels[l + 1];
    for (int y = 0; y < fine.h; ++y) {
      for (int x = 0; x < fine.w; ++x) {
        const std::size_t f = static_cast<std::size_t>(y) * fine.w + x;
        if (fine.weight[f] > 0.0f) continue;
        const std::size_t c = static_cast<std::size_t>(y / 2) * coarse.w + x / 2;
        const float inv = 1.0f / coarse.weight[c];
        fine.r[f] = coarse.r[c] * inv;
        fine.g[f] = coarse.g[c] * inv;
        fine.b[f] = coarse.b[c] * inv;
        fine.weight[f] = 1.0f;
      }
    }
  }
  int filled = 0;
  const auto to8 = [](float v) {
    return static_cast<std::uint8_t>(std::clamp(v + 0.5f, 0.0f, 255.0f));
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (state[i] != empty) continue;
    color[i] = Rgb8{to8(base.r[i]), to8(base.g[i]), to8(base.b[i])};
    state[i] = static_cast<std::uint8_t>(PixelState::kFilled);
    ++filled;
  }
  return filled;
}

}  // namespace sonomap::perception
