#include "sonomap/io/tum_rgbd.hpp"

#include <algorithm>
#include <cmath>
#include <system_error>

#include <fmt/format.h>

#include "file_reading.hpp"

namespace sonomap::io {
namespace {

using detail::TumListEntry;

/// Calls `handle(line_number, tokens)` for each non-blank, non-comment line of `text`.
template <typename Handler>
Status forEachDataLine(std::string_view text, Handler&& handle) {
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
    auto K = detail::readIntrinsicsFile(intrinsics_path, 640, 480);
    if (!K) return K.error();
    source->intrinsics_ = *K;
  } else {
    std::filesystem::path absolute = std::filesystem::absolute(folder, ec);
    std::string name = (ec ? folder : absolute).lexically_normal().string();
    source->intrinsics_ = tumDefaultIntrinsics(name);
  }

  std::vector<TumListEntry> rgb_sorted = *rgb;
  std::stable_sort(
      rgb_sorted.begin(), rgb_sorted.end(),
      [](const TumListEntry& a, const TumListEntry& b) { return a.timestamp_s < b.timestamp_s; });
  source->stats_.depth_images = depth->size();
  for (std::size_t i = 0; i < depth->size(); ++i) {
    const TumListEntry& d = (*depth)[i];
    // Nearest rgb timestamp: the first at or after d, or the one before it.
    const auto after =
        std::lower_bound(rgb_sorted.begin(), rgb_sorted.end(), d.timestamp_s,
                         [](const TumListEntry& e, double t) { return e.timestamp_s < t; });
    const TumListEntry* best = nullptr;
    if (after != rgb_sorted.end()) best = &*after;
    if (after != rgb_sorted.begin()) {
      const TumListEntry* before = &*(after - 1);
      if (best == nullptr ||
          d.timestamp_s - before->timestamp_s < best->timestamp_s - d.timestamp_s) {
        best = before;
      }
    }
    if (best == nullptr ||
        std::abs(best->timestamp_s - d.timestamp_s) > options.max_association_dt_s) {
      ++source->stats_.skipped_no_color;
      continue;
    }
    const auto pose = interpolatePose(*truth, d.timestamp_s, options.max_pose_gap_s);
    if (!pose) {
      ++source->stats_.skipped_no_pose;
      continue;
    }
    source->frames_.push_back(
        {i, d.timestamp_s, best->timestamp_s, folder / d.file, folder / best->file, *pose});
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
  if (depth->width() != intrinsics_.width_px || depth->height() != intrinsics_.height_px) {
    return makeError("{}: image is {}x{} but the camera intrinsics are for {}x{}",
                     entry.depth_path.string(), depth->width(), depth->height(),
                     intrinsics_.width_px, intrinsics_.height_px);
  }
  frame.depth_m = std::move(*depth);
  frame.color = std::move(*color);
  return frame;
}

std::string TumSource::description() const {
  return fmt::format(
      "TUM RGB-D folder {}, {} frames ({} depth images; {} skipped without rgb, {} without pose)",
      folder_.string(), frames_.size(), stats_.depth_images, stats_.skipped_no_color,
      stats_.skipped_no_pose);
}

}  // namespace sonomap::io
