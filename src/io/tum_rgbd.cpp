#include "sonomap/io/tum_rgbd.hpp"

#include <algorithm>
#include <cmath>
#include <system_error>

#include <fmt/format.h>

#include "file_reading.hpp"
#include "sonomap/core/category.hpp"

namespace sonomap::io {
namespace {

using detail::TumListEntry;

/// Calls `handle(line_number, tokens)` for each non-blank, non-comment line of `text`.
template <typename Handler>
Status forEachDataLine(std::string_view text, Handler&& handle) {
  text = detail::withoutBom(text);
  std::size_t pos = 0;
  std::size_t line_number = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_number;
    const auto tokens = detail::splitBlanks(line);
    if (tokens.empty() || tokens.front().starts_with('#')) continue;
    if (Status status = handle(line_number, tokens); !status) return status;
  }
  return {};
}

/// Timestamps of a list must increase strictly: TUM lists are written in time order, and a
/// repeated or earlier timestamp means a damaged or hand-merged file whose frames are ambiguous.
Status checkIncreasing(const std::string& source, double previous_s, std::size_t previous_line,
                       double timestamp_s, std::size_t line) {
  if (previous_line == 0 || timestamp_s > previous_s) return {};
  if (timestamp_s == previous_s) {
    return makeError("{}: line {}: timestamp {:.6f} repeats line {}", source, line, timestamp_s,
                     previous_line);
  }
  return makeError(
      "{}: line {}: timestamp {:.6f} is earlier than {:.6f} on line {} (timestamps must increase)",
      source, line, timestamp_s, previous_s, previous_line);
}

template <typename Loaded>
Expected<Loaded> loadText(const std::filesystem::path& path,
                          Expected<Loaded> (*parse)(std::string_view, const std::string&)) {
  auto bytes = detail::readFileBytes(path);
  if (!bytes) return bytes.error();
  return parse(std::string_view(reinterpret_cast<const char*>(bytes->data()), bytes->size()),
               path.string());
}

}  // namespace

namespace detail {

Expected<std::vector<TumListEntry>> parseTumImageList(std::string_view text,
                                                      const std::string& source) {
  std::vector<TumListEntry> entries;
  std::size_t previous_line = 0;
  Status status = forEachDataLine(
      text, [&](std::size_t line, const std::vector<std::string_view>& tokens) -> Status {
        if (tokens.size() != 2) {
          return makeError("{}: line {}: expected 'timestamp filename', found {} fields", source,
                           line, tokens.size());
        }
        TumListEntry entry;
        if (!parseDouble(tokens[0], entry.timestamp_s)) {
          return makeError("{}: line {}: '{}' is not a timestamp", source, line,
                           std::string(tokens[0]));
        }
        if (!entries.empty()) {
          if (Status s = checkIncreasing(source, entries.back().timestamp_s, previous_line,
                                         entry.timestamp_s, line);
              !s) {
            return s;
          }
        }
        previous_line = line;
        entry.file = std::string(tokens[1]);
        entries.push_back(std::move(entry));
        return {};
      });
  if (!status) return status.error();
  return entries;
}

Expected<std::vector<TumPoseSample>> parseTumGroundTruth(std::string_view text,
                                                         const std::string& source) {
  std::vector<TumPoseSample> samples;
  std::size_t previous_line = 0;
  Status status = forEachDataLine(
      text, [&](std::size_t line, const std::vector<std::string_view>& tokens) -> Status {
        if (tokens.size() != 8) {
          return makeError(
              "{}: line {}: expected 'timestamp tx ty tz qx qy qz qw', found {} fields", source,
              line, tokens.size());
        }
        double v[8];
        for (int i = 0; i < 8; ++i) {
          if (!parseDouble(tokens[i], v[i])) {
            return makeError("{}: line {}: '{}' is not a finite number", source, line,
                             std::string(tokens[i]));
          }
        }
        if (!samples.empty()) {
          if (Status s =
                  checkIncreasing(source, samples.back().timestamp_s, previous_line, v[0], line);
              !s) {
            return s;
          }
        }
        previous_line = line;
        auto T = rigidTransformFromQuaternion(Eigen::Vector3d(v[1], v[2], v[3]),
                                              Eigen::Quaterniond(v[7], v[4], v[5], v[6]),
                                              fmt::format("{}: line {}", source, line));
        if (!T) return T.error();
        samples.push_back({v[0], *T});
        return {};
      });
  if (!status) return status.error();
  return samples;
}

}  // namespace detail

namespace {

Expected<std::vector<TumListEntry>> readImageList(const std::filesystem::path& path) {
  return loadText(path, &detail::parseTumImageList);
}

Expected<std::vector<TumPoseSample>> readGroundTruth(const std::filesystem::path& path) {
  return loadText(path, &detail::parseTumGroundTruth);
}

const TumListEntry* nearestWithin(const std::vector<TumListEntry>& sorted, double timestamp_s,
                                  double max_dt_s) {
  return detail::nearestWithin(sorted, timestamp_s, max_dt_s, 1.0,
                               [](const TumListEntry& e) { return e.timestamp_s; });
}

std::vector<TumListEntry> sortedByTime(std::vector<TumListEntry> list) {
  std::stable_sort(list.begin(), list.end(), [](const TumListEntry& a, const TumListEntry& b) {
    return a.timestamp_s < b.timestamp_s;
  });
  return list;
}

}  // namespace

bool looksLikeTum(const std::filesystem::path& folder) {
  std::error_code ec;
  return std::filesystem::is_regular_file(folder / "rgb.txt", ec) &&
         std::filesystem::is_regular_file(folder / "depth.txt", ec);
}

PinholeIntrinsics tumDefaultIntrinsics(const std::string& folder_name) {
  // Calibrated values published with the benchmark (vision.in.tum.de, "File Formats").
  if (folder_name.find("freiburg1") != std::string::npos)
    return {640, 480, 517.3, 516.5, 318.6, 255.3};
  if (folder_name.find("freiburg2") != std::string::npos)
    return {640, 480, 520.9, 521.0, 325.1, 249.7};
  if (folder_name.find("freiburg3") != std::string::npos)
    return {640, 480, 535.4, 539.2, 320.1, 247.6};
  return {640, 480, 525.0, 525.0, 319.5, 239.5};
}

std::optional<Transform> interpolatePose(const std::vector<TumPoseSample>& samples,
                                         double timestamp_s, double max_gap_s) {
  const auto after =
      std::lower_bound(samples.begin(), samples.end(), timestamp_s,
                       [](const TumPoseSample& s, double t) { return s.timestamp_s < t; });
  if (after == samples.end()) return std::nullopt;
  if (after->timestamp_s == timestamp_s) return after->T_W_S;
  if (after == samples.begin()) return std::nullopt;
  const TumPoseSample& a = *(after - 1);
  const TumPoseSample& b = *after;
  // The slack keeps a gap written as exactly max_gap_s in decimal text (1.0 -> 1.1) acceptable.
  if (b.timestamp_s - a.timestamp_s > max_gap_s + 1e-9) return std::nullopt;
  const double alpha = (timestamp_s - a.timestamp_s) / (b.timestamp_s - a.timestamp_s);
  const Eigen::Quaterniond qa(a.T_W_S.linear());
  const Eigen::Quaterniond qb(b.T_W_S.linear());
  Transform T = Transform::Identity();
  T.linear() = qa.slerp(alpha, qb).toRotationMatrix();  // slerp takes the shorter arc
  T.translation() = (1.0 - alpha) * a.T_W_S.translation() + alpha * b.T_W_S.translation();
  return T;
}

Expected<std::unique_ptr<TumSource>> TumSource::open(const std::filesystem::path& folder,
                                                     const TumOptions& options) {
  std::error_code ec;
  if (!std::filesystem::is_directory(folder, ec)) {
    return makeError("{}: not a directory", folder.string());
  }
  if (!(options.max_association_dt_s >= 0.0) || !(options.max_pose_gap_s > 0.0) ||
      !(options.depth_scale_m > 0.0)) {
    return makeError(
        "{}: TUM options need max_association_dt_s >= 0, max_pose_gap_s > 0, depth_scale_m > 0",
        folder.string());
  }
  auto rgb = readImageList(folder / "rgb.txt");
  if (!rgb) return rgb.error();
  auto depth = readImageList(folder / "depth.txt");
  if (!depth) return depth.error();
  auto truth = readGroundTruth(folder / "groundtruth.txt");
  if (!truth) return truth.error();
  if (truth->empty()) {
    return makeError("{}: no poses (a TUM folder needs ground-truth poses to map)",
                     (folder / "groundtruth.txt").string());
  }

  std::unique_ptr<TumSource> source(new TumSource());
  source->folder_ = folder;
  source->options_ = options;
  const std::filesystem::path intrinsics_path = folder / "camera-intrinsics.txt";
  if (std::filesystem::exists(intrinsics_path, ec)) {
    // The image size is the frames' own, set in read().
    auto K = detail::readCameraMatrixFile(intrinsics_path);
    if (!K) return K.error();
    source->intrinsics_ = *K;
    source->intrinsics_path_ = intrinsics_path;
  } else {
    std::filesystem::path absolute = std::filesystem::absolute(folder, ec);
    std::string name = (ec ? folder : absolute).lexically_normal().string();
    source->intrinsics_ = tumDefaultIntrinsics(name);
  }

  // Ground-truth labels: labels.txt first, else a labels/ folder.
  std::vector<TumListEntry> labels_sorted;
  const std::filesystem::path labels_list_path = folder / "labels.txt";
  if (std::filesystem::is_regular_file(labels_list_path, ec)) {
    auto labels = readImageList(labels_list_path);
    if (!labels) return labels.error();
    labels_sorted = sortedByTime(std::move(*labels));
    source->labels_list_path_ = labels_list_path;
  } else if (std::filesystem::is_directory(folder / "labels", ec)) {
    source->labels_dir_ = folder / "labels";
  }

  const std::vector<TumListEntry> rgb_sorted = sortedByTime(*rgb);
  source->stats_.depth_images = depth->size();
  for (std::size_t i = 0; i < depth->size(); ++i) {
    const TumListEntry& d = (*depth)[i];
    const TumListEntry* best =
        nearestWithin(rgb_sorted, d.timestamp_s, options.max_association_dt_s);
    if (best == nullptr) {
      ++source->stats_.skipped_no_color;
      continue;
    }
    const auto pose = interpolatePose(*truth, d.timestamp_s, options.max_pose_gap_s);
    if (!pose) {
      ++source->stats_.skipped_no_pose;
      continue;
    }
    Entry entry;
    entry.depth_line_index = i;
    entry.depth_timestamp_s = d.timestamp_s;
    entry.rgb_timestamp_s = best->timestamp_s;
    entry.depth_path = folder / d.file;
    entry.rgb_path = folder / best->file;
    entry.T_W_S = *pose;
    if (!source->labels_list_path_.empty()) {
      if (const TumListEntry* label =
              nearestWithin(labels_sorted, d.timestamp_s, options.max_association_dt_s)) {
        entry.label_path = folder / label->file;
      }
    } else if (!source->labels_dir_.empty()) {
      entry.label_path = source->labels_dir_ / entry.depth_path.filename();
    }
    source->frames_.push_back(std::move(entry));
  }
  source->stats_.frames = source->frames_.size();
  if (source->frames_.empty()) {
    return makeError(
        "{}: no usable frames: {} depth images, {} without an rgb image within {} s, {} without a "
        "ground-truth "
        "pose",
        folder.string(), source->stats_.depth_images, source->stats_.skipped_no_color,
        options.max_association_dt_s, source->stats_.skipped_no_pose);
  }
  return source;
}

Expected<Frame> TumSource::read(std::size_t position) const {
  if (position >= frames_.size()) {
    return makeError("{}: frame position {} is out of range (0..{})", folder_.string(), position,
                     frames_.size() - 1);
  }
  const Entry& entry = frames_[position];
  Frame frame;
  frame.index = entry.depth_line_index;
  frame.timestamp_s = entry.depth_timestamp_s;
  frame.source = entry.depth_path.string();
  frame.T_W_S = entry.T_W_S;
  frame.intrinsics = intrinsics_;
  auto depth = detail::readDepthImage(entry.depth_path, options_.depth_scale_m, {});
  if (!depth) return depth.error();
  auto color = detail::readColorImage(entry.rgb_path);
  if (!color) return color.error();
  if (color->width() != depth->width() || color->height() != depth->height()) {
    return makeError("{}: color image is {}x{} but the depth image {} is {}x{}",
                     entry.rgb_path.string(), color->width(), color->height(),
                     entry.depth_path.string(), depth->width(), depth->height());
  }
  if (intrinsics_path_.empty()) {
    if (depth->width() != intrinsics_.width_px || depth->height() != intrinsics_.height_px) {
      return makeError(
          "{}: image is {}x{} but {} has no camera-intrinsics.txt and the default TUM intrinsics "
          "are for {}x{}; add camera-intrinsics.txt (a 3x3 K 'fx 0 cx / 0 fy cy / 0 0 1' for "
          "{}x{} images) to the folder",
          entry.depth_path.string(), depth->width(), depth->height(), folder_.string(),
          intrinsics_.width_px, intrinsics_.height_px, depth->width(), depth->height());
    }
  } else {
    auto K = detail::intrinsicsForImage(intrinsics_, depth->width(), depth->height(),
                                        intrinsics_path_.string(), entry.depth_path);
    if (!K) return K.error();
    frame.intrinsics = *K;
  }
  frame.depth_m = std::move(*depth);
  frame.color = std::move(*color);
  return frame;
}

bool TumSource::hasLabels() const { return !labels_list_path_.empty() || !labels_dir_.empty(); }

Expected<Image<std::uint8_t>> TumSource::readLabels(std::size_t position) const {
  if (position >= frames_.size()) {
    return makeError("{}: frame position {} is out of range (0..{})", folder_.string(), position,
                     frames_.size() - 1);
  }
  const Entry& entry = frames_[position];
  const std::size_t frame_index = entry.depth_line_index;
  if (!hasLabels()) {
    return makeError("{}: no ground-truth labels (neither labels.txt nor a labels/ folder)",
                     folder_.string());
  }
  if (entry.label_path.empty()) {
    return makeError("{}: no label image within {} s of frame {} (depth image {} at {:.6f} s)",
                     labels_list_path_.string(), options_.max_association_dt_s, frame_index,
                     entry.depth_path.string(), entry.depth_timestamp_s);
  }
  const std::string label_file = entry.label_path.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(entry.label_path, ec)) {
    return makeError("{}: file not found (the label image of frame {}, depth image {})", label_file,
                     frame_index, entry.depth_path.string());
  }
  auto labels = detail::readLabelImage(entry.label_path);
  if (!labels) {
    return makeError("{} (the label image of frame {})", labels.error().message, frame_index);
  }
  auto depth_size = detail::readPngSize(entry.depth_path);
  if (!depth_size) {
    return makeError("{} (the depth image of frame {})", depth_size.error().message, frame_index);
  }
  if (labels->width() != depth_size->width_px || labels->height() != depth_size->height_px) {
    return makeError("{}: label image is {}x{} but the depth image {} of frame {} is {}x{}",
                     label_file, labels->width(), labels->height(), entry.depth_path.string(),
                     frame_index, depth_size->width_px, depth_size->height_px);
  }
  for (int y = 0; y < labels->height(); ++y) {
    for (int x = 0; x < labels->width(); ++x) {
      const std::uint8_t value = (*labels)(x, y);
      if (value >= kNumCategories && value != kUnknownLabel) {
        return makeError(
            "{}: pixel ({}, {}) has label {}, not a category id (0..{}, or {} for unknown) (the "
            "label image of frame {})",
            label_file, x, y, static_cast<int>(value), kNumCategories - 1,
            static_cast<int>(kUnknownLabel), frame_index);
      }
    }
  }
  return labels;
}

std::string TumSource::description() const {
  return fmt::format(
      "TUM RGB-D folder {}, {} frames ({} depth images; {} skipped without rgb, {} without pose)",
      folder_.string(), frames_.size(), stats_.depth_images, stats_.skipped_no_color,
      stats_.skipped_no_pose);
}

}  // namespace sonomap::io
