#pragma once
// The parts of a mapping run that `sonomap map`, `sonomap demo` and `sonomap bench pipeline`
// share: the perception chain as a pipeline labeler, and the outputs written after mapping.

#include <cstddef>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "sonomap/acoustics/room_acoustics.hpp"
#include "sonomap/map/voxel_map.hpp"
#include "sonomap/perception/cloud_segmentation.hpp"
#include "sonomap/perception/segmenter.hpp"
#include "sonomap/pipeline/geometry_mapping.hpp"
#include "sonomap/pipeline/map_config.hpp"

namespace sonomap::app {

/// The perception chain (project, fill holes, CNN, categories, CRF, points) with running totals
/// of its stage times. Thread-safe: one frame at a time goes through the network.
class PerceptionLabeling {
 public:
  /// The model named in `config`, or kDefaultModelName. nullptr with a warning on stderr when
  /// labels are off or the default model is not installed; a named model that cannot be loaded
  /// is an error.
  static Expected<std::shared_ptr<PerceptionLabeling>> create(
      const pipeline::MapConfig::Perception& config, const std::string& command);

  /// The labeler for the pipeline. Frames whose index is in `render_frames` also get a figure
  /// (image, CNN, CRF) written to `frames_dir`/frame_NNNNNN.png.
  [[nodiscard]] pipeline::CloudLabeler labeler(std::set<std::size_t> render_frames = {},
                                               std::filesystem::path frames_dir = {});

  /// The network's own labels for `image` at its resolution (CNN and categories, no CRF): what
  /// `sonomap segment` gives, the ceiling the 3-D labels are compared with.
  [[nodiscard]] Expected<Image<std::uint8_t>> networkLabels(const Image<Rgb8>& image);

  [[nodiscard]] std::string description() const;
  [[nodiscard]] perception::PerceptionTimes totals() const;
  [[nodiscard]] std::size_t frames() const;
  [[nodiscard]] std::vector<std::string> figuresWritten() const;

 private:
  PerceptionLabeling() = default;
  Status label(const Frame& frame, PointCloud& cloud_S, bool figure,
               const std::filesystem::path& frames_dir);

  std::unique_ptr<perception::Segmenter> segmenter_;
  perception::LabelMapping mapping_;
  perception::CloudSegmentationOptions options_;
  std::string model_name_;
  pipeline::LabelSource label_source_ = pipeline::LabelSource::kColor;
  pipeline::LabelFusion fusion_ = pipeline::LabelFusion::kCount;
  mutable std::mutex mutex_;
  perception::PerceptionTimes totals_;
  std::size_t frames_ = 0;
  std::vector<std::string> figures_;
};

/// What writeMapOutputs wrote and how long each took.
struct MapOutputs {
  std::vector<std::string> files;                       ///< file names inside the folder
  std::vector<std::pair<std::string, double>> seconds;  ///< per output
  std::optional<acoustics::RoomAcousticsReport> report;
  std::vector<std::string> warnings;  ///< outputs skipped, and why
};

/// Writes map.smap and, as `output` selects, map.ply + map_material.ply, map.ot +
/// map_material.ot, the surface mesh with materials (map.glb / .gltf / .obj), acoustics.json and
/// the map renders (map_color.png, map_material.png). Every file is written atomically.
/// `up_W`: the scene's up for the renders (the mean camera up of the run; +z for z-up worlds).
[[nodiscard]] Expected<MapOutputs> writeMapOutputs(
    const map::VoxelMap& map, const pipeline::MapConfig::Output& output,
    const std::filesystem::path& dir, const Eigen::Vector3d& up_W = Eigen::Vector3d::UnitZ());

/// Every file a mapping run may write into its folder (writeMapOutputs, config.yaml, the frame
/// figures), for clearing an earlier run's outputs; "frames/frame_*.png" matches by prefix.
[[nodiscard]] std::vector<std::string> mapOutputNames();

/// The unit direction of a sum of camera up vectors; +z if it is (near) zero.
[[nodiscard]] Eigen::Vector3d sceneUp(const Eigen::Vector3d& camera_up_sum_W);

/// Peak resident memory of this process (VmHWM), bytes; 0 if unknown.
[[nodiscard]] std::size_t peakResidentBytes();

}  // namespace sonomap::app
