#include "sonomap/render/figures.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include <fmt/format.h>

#include "sonomap/map/voxel_map.hpp"
#include "sonomap/perception/label_image.hpp"

namespace sonomap::render {

namespace {

std::string defaultMapCaption(const map::VoxelMap& map, const MapFigureOptions& options,
                              const MapViewStats& stats) {
  std::string caption =
      fmt::format("{} map, {:g} cm voxels, {} voxels shown",
                  options.view.mode == MapColoring::kMaterial ? "Material" : "Color",
                  map.resolution_m() * 100.0, stats.drawn_voxels);
  std::vector<std::string> hidden;
  for (const std::uint8_t c : options.view.hide_categories) hidden.emplace_back(categoryName(c));
  if (!std::isnan(options.view.hide_above_m)) {
    hidden.push_back(fmt::format("voxels above {:.2f} m", options.view.hide_above_m));
  }
  if (!hidden.empty()) {
    caption += fmt::format("; {} hidden", fmt::join(hidden, ", "));
    caption += stats.hidden_voxels > 0
                   ? fmt::format(" ({} voxels, cut away to see inside)", stats.hidden_voxels)
                   : std::string(" (none in this map)");
  }
  return caption;
}

/// Labels at image size (nearest-neighbour if the segmentation has another size).
Image<std::uint8_t> labelsAt(const perception::CategorySegmentation& seg, int width, int height) {
  if (seg.labels.width() == width && seg.labels.height() == height) return seg.labels;
  return perception::resizeLabelsNearest(seg.labels, seg.labels.width(), seg.labels.height(), width,
                                         height);
}

/// A panel with its label in a bar above it.
Image<Rgb8> labelled(const Image<Rgb8>& panel, const std::string& label, double scale) {
  return addCaption(panel, {label}, true, scale);
}

}  // namespace

Expected<Image<Rgb8>> renderMapFigure(const map::VoxelMap& map, const Camera& camera,
                                      const MapFigureOptions& options) {
  auto render = renderMapView(map, camera, options.view);
  if (!render) return render.error();
  Image<Rgb8> image = std::move(render->image);
  const MapViewStats& stats = render->stats;
  const double scale = textScaleFor(image.width(), image.height());
  if (options.legend && options.view.mode == MapColoring::kMaterial) {
    LegendStyle style;
    style.text_scale = scale * 0.92;
    style.swatch_px = std::max(10, static_cast<int>(std::lround(30.0 * style.text_scale)));
    style.padding_px = std::max(5, static_cast<int>(std::lround(16.0 * style.text_scale)));
    const int offset = std::max(6, image.width() / 80);
    const Legend legend =
        renderLegend(categoryLegendEntries(stats.category_voxels, options.percentages,
                                           options.view.unknown_color),
                     style);
    // The corner where the legend hides the fewest map pixels (top-left on ties).
    const int lw = legend.image.width();
    const int lh = legend.image.height();
    const std::array<std::array<int, 2>, 4> corners = {
        {{offset, offset},
         {image.width() - lw - offset, offset},
         {offset, image.height() - lh - offset},
         {image.width() - lw - offset, image.height() - lh - offset}}};
    std::size_t best = 0;
    std::size_t best_covered = std::numeric_limits<std::size_t>::max();
    for (std::size_t c = 0; c < corners.size(); ++c) {
      std::size_t covered = 0;
      for (int y = std::max(0, corners[c][1]); y < std::min(image.height(), corners[c][1] + lh);
           ++y) {
        for (int x = std::max(0, corners[c][0]); x < std::min(image.width(), corners[c][0] + lw);
             ++x) {
          covered += render->covered(x, y);
        }
      }
      if (covered < best_covered) {
        best_covered = covered;
        best = c;
      }
    }
    paste(image, legend.image, corners[best][0], corners[best][1]);
  }
  if (!options.show_caption) return image;
  const std::string caption =
      options.caption.empty() ? defaultMapCaption(map, options, stats) : options.caption;
  return addCaption(image, {caption}, false, scale);
}

Expected<Image<Rgb8>> renderFramePanels(const perception::ProjectedImage& image,
                                        const perception::CategorySegmentation* before_crf,
                                        const perception::CategorySegmentation& after_crf,
                                        const FramePanelOptions& options) {
  if (image.color.empty()) return makeError("frame panels: the projected image is empty");
  if (after_crf.labels.empty() || (before_crf && before_crf->labels.empty())) {
    return makeError("frame panels: a segmentation is empty");
  }
  const int w = image.width();
  const int h = image.height();
  // Labels as large as asked, but small enough for the longest to fit in a panel (small
  // images, e.g. the 320x240 that `sonomap map` segments); wrapped if still too long.
  double scale = options.text_scale;
  for (const std::string* label :
       {&options.image_label, &options.before_label, &options.after_label}) {
    const int width_at_1 = std::max(1, textSize(*label, 1.0)[0]);
    scale = std::min(scale, static_cast<double>(w - 20) / width_at_1);
  }
  scale = std::max(scale, 0.35);

  std::vector<Image<Rgb8>> panels;
  panels.push_back(labelled(image.color, options.image_label, scale));
  std::array<std::size_t, kNumCategories + 1> counts{};
  std::array<bool, kNumCategories + 1> present{};
  const auto addSegmentation = [&](const perception::CategorySegmentation& seg,
                                   const std::string& label, bool count) {
    const Image<std::uint8_t> labels = labelsAt(seg, w, h);
    for (std::size_t i = 0; i < labels.size(); ++i) {
      const std::size_t bin = labels[i] < kNumCategories ? labels[i] : kNumCategories;
      present[bin] = true;
      if (count) ++counts[bin];
    }
    panels.push_back(labelled(perception::colorizeCategories(labels), label, scale));
  };
  if (before_crf) addSegmentation(*before_crf, options.before_label, false);
  addSegmentation(after_crf, options.after_label, true);

  // Categories seen in either segmentation; shares are those of the final one.
  std::array<std::size_t, kNumCategories + 1> legend_counts{};
  for (std::size_t i = 0; i < counts.size(); ++i)
    legend_counts[i] = present[i] ? std::max<std::size_t>(counts[i], 1) : 0;
  std::vector<LegendEntry> entries = categoryLegendEntries(legend_counts, false, kUnknownColor);
  if (options.percentages) {
    std::size_t total = 0;
    for (const std::size_t c : counts) total += c;
    for (auto& e : entries) {
      const std::size_t bin = e.category < kNumCategories ? e.category : kNumCategories;
      e.text += fmt::format(" {:.1f}%", 100.0 * static_cast<double>(counts[bin]) /
                                            static_cast<double>(std::max<std::size_t>(total, 1)));
    }
  }
  LegendStyle style;
  style.horizontal = true;
  style.title = options.percentages ? "Categories (pixel share, last panel)" : "Categories";
  style.text_scale = scale * 0.9;
  std::vector<const Image<Rgb8>*> row;
  for (const auto& p : panels) row.push_back(&p);
  Image<Rgb8> figure = hconcat(row, 8);

  // The legend in as many one-row boxes as needed to fit the panels' width (the title in the
  // first), each centered; a single entry wider than the figure makes the figure grow.
  std::vector<Image<Rgb8>> legend_rows;
  std::vector<LegendEntry> pending;
  const auto flush = [&] {
    if (pending.empty()) return;
    legend_rows.push_back(renderLegend(pending, style).image);
    pending.clear();
    style.title.clear();
  };
  for (const auto& e : entries) {
    pending.push_back(e);
    if (pending.size() > 1 && renderLegend(pending, style).image.width() > figure.width()) {
      pending.pop_back();
      flush();
      pending.push_back(e);
    }
  }
  flush();
  std::vector<Image<Rgb8>> centered;
  for (const auto& r : legend_rows) {
    Image<Rgb8> c(std::max(figure.width(), r.width()), r.height(), {255, 255, 255});
    paste(c, r, (c.width() - r.width()) / 2, 0);
    centered.push_back(std::move(c));
  }
  std::vector<const Image<Rgb8>*> column = {&figure};
  for (const auto& c : centered) column.push_back(&c);
  figure = vconcat(column, 6);
  if (!options.title.empty()) figure = addCaption(figure, {options.title}, true, scale * 1.1);
  return figure;
}

}  // namespace sonomap::render
