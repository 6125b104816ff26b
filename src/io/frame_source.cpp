#include "sonomap/io/frame_source.hpp"

#include <charconv>
#include <string_view>
#include <system_error>

#include "sonomap/io/rosbag.hpp"
#include "sonomap/io/seven_scenes.hpp"
#include "sonomap/io/synthetic_scene.hpp"
#include "sonomap/io/tum_rgbd.hpp"

namespace sonomap::io {

namespace {

constexpr std::string_view kSyntheticOffice = "synthetic:office";

/// "synthetic:office" or "synthetic:office:N" (N frames, default 300): the synthetic office
/// along the robot path, so that the CLI can run end to end without any dataset on disk.
Expected<std::unique_ptr<FrameSource>> openSyntheticOffice(std::string_view spec) {
  std::size_t frames = 300;
  std::string_view rest = spec.substr(kSyntheticOffice.size());
  if (!rest.empty()) {
    const std::string_view digits = rest.substr(1);
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), frames);
    if (rest.front() != ':' || digits.empty() || ec != std::errc() ||
        end != digits.data() + digits.size() || frames == 0 || frames > 1000000) {
      return makeError("{}: expected synthetic:office or synthetic:office:N with 1 <= N <= 1000000",
                       std::string(spec));
    }
  }
  SyntheticScene scene = makeOfficeScene();
  std::vector<Transform> path = makeRobotPath(scene, frames);
  return std::unique_ptr<FrameSource>(new SyntheticSource(std::move(scene), std::move(path)));
}

}  // namespace

Expected<std::unique_ptr<FrameSource>> openDataset(const std::filesystem::path& folder,
                                                   const BagOptions& bag) {
  const std::string spec = folder.string();
  if (spec.starts_with(kSyntheticOffice)) return openSyntheticOffice(spec);
  std::error_code ec;
  if (!std::filesystem::exists(folder, ec)) {
    return makeError("{}: dataset folder does not exist", folder.string());
  }
  if (looksLikeBag(folder) || folder.extension() == ".bag") {
    auto source = BagSource::open(folder, bag);
    if (!source) return source.error();
    return std::unique_ptr<FrameSource>(std::move(*source));
  }
  if (!std::filesystem::is_directory(folder, ec)) {
    return makeError("{}: not a directory (a dataset is a folder or a ROS .bag file)",
                     folder.string());
  }
  // TUM first: its folders hold rgb/ and depth/ subfolders, never frame-*.depth.png files.
  if (looksLikeTum(folder)) {
    auto source = TumSource::open(folder);
    if (!source) return source.error();
    return std::unique_ptr<FrameSource>(std::move(*source));
  }
  if (looksLikeSevenScenes(folder)) {
    auto source = SevenScenesSource::open(folder);
    if (!source) return source.error();
    return std::unique_ptr<FrameSource>(std::move(*source));
  }
  // The original 7-Scenes archives hold one seq-NN folder per sequence.
  if (looksLikeSevenScenes(folder / "seq-01")) {
    return makeError("{}: holds 7-Scenes sequence folders; open one of them, e.g. {}",
                     folder.string(), (folder / "seq-01").string());
  }
  return makeError(
      "{}: unrecognized dataset layout (expected 7-Scenes "
      "frame-NNNNNN.depth.png/.color.jpg/.pose.txt with "
      "camera-intrinsics.txt, or TUM RGB-D rgb.txt + depth.txt + groundtruth.txt; or a ROS .bag "
      "file)",
      folder.string());
}

}  // namespace sonomap::io
