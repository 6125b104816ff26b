#pragma once
// A random-access sequence of sensor frames (dataset folder, synthetic scene, ...).

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>

#include "sonomap/core/error.hpp"
#include "sonomap/core/frame.hpp"
#include "sonomap/io/bag_options.hpp"

namespace sonomap::io {

/// A sequence of frames that can be read in any order. Implementations keep no mutable state in
/// read(), so several threads may read different (or the same) positions concurrently.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// Number of frames available.
  [[nodiscard]] virtual std::size_t size() const = 0;
  /// Loads the frame at `position` (0..size()-1); file problems come back as an Error naming the
  /// file. Safe to call from several threads.
  [[nodiscard]] virtual Expected<Frame> read(std::size_t position) const = 0;
  /// One line for logs, e.g. "7-Scenes folder <path>, 300 frames".
  [[nodiscard]] virtual std::string description() const = 0;
};

/// Opens a dataset folder, detecting the layout from its contents: 7-Scenes
/// (`frame-NNNNNN.depth.png` files) or TUM RGB-D (`rgb.txt` + `depth.txt` + `groundtruth.txt`).
/// Uses each reader's default options; a folder of neither layout is a clear error. The name
/// `synthetic:office[:N]` (not a folder) opens the synthetic office seen along the robot path,
/// N frames (default 300) of 640x480 with ground-truth categories (io/synthetic_scene.hpp).
/// A ROS bag file (io/rosbag.hpp) is read with `bag`'s topics and frames.
[[nodiscard]] Expected<std::unique_ptr<FrameSource>> openDataset(
    const std::filesystem::path& folder, const BagOptions& bag = {});

}  // namespace sonomap::io
