#pragma once
// Every option of a `sonomap map` run, with defaults, readable from YAML (docs/config.md,
// config/example.yaml). Precedence in the CLI: defaults < --config file < flags given.

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "sonomap/core/error.hpp"
#include "sonomap/io/bag_options.hpp"

namespace sonomap::pipeline {

enum class CrfMode { kRgb, kLab };
/// Which image the network segments for organized RGB-D frames (docs/perception.md).
enum class LabelSource { kColor, kProjection };
/// How a point's label enters its voxel's material histogram: one count (the paper), or a weight
/// that grows with the network's confidence in it (1 + 15 x confidence).
enum class LabelFusion { kCount, kConfidence };
enum class MeshFormat { kNone, kGlb, kGltf, kObj };
/// Free-space rays of a run (docs/mapping.md): kOctant, per endpoint voxel the first ray into
/// each of its 8 octants (the default); kExact, every point's ray (OctoMap's result voxel for
/// voxel); kVoxel, one ray per endpoint voxel to its centre (OctoMap's discretize mode, fastest).
enum class RayMode { kOctant, kExact, kVoxel };

struct MapConfig {
  struct Input {
    std::string frames = ":";  ///< "A:B", A inclusive, B exclusive, either side may be empty
    int stride_px = 1;         ///< keep every K-th pixel in x and y
    double min_depth_m = 0.1;
    double max_depth_m = 4.0;
    /// For a ROS bag: its topics and TF frames (keys bag_depth_topic, bag_color_topic,
    /// bag_camera_info_topic, bag_world_frame, bag_sensor_frame).
    io::BagOptions bag;
  } input;

  struct Map {
    double resolution_m = 0.05;
    double max_range_m = -1.0;        ///< rays longer than this only clear space; <= 0: off
    int threads = 2;                  ///< ray-casting threads
    RayMode rays = RayMode::kOctant;  ///< which points cast free-space rays (`exact_rays: true`
                                      ///< in older configs reads as `rays: exact`)
    double max_memory_mib = 0.0;      ///< stop with an error when the map grows beyond; 0: no limit
    /// Points outside this world-frame box (min x y z, max x y z, metres) stop the run; empty:
    /// no limit.
    std::vector<double> extent_m;
  } map;

  struct Perception {
    bool enabled = true;  ///< false: geometry and color only
    std::string model;    ///< name or .onnx/.json path; empty: the default model if installed
    /// OpenCV DNN threads. Two on the reference 2-core machine (7-Scenes, 300 frames): offline
    /// 5.1 instead of 4.0 frames/s, real-time keyframes 3.9 instead of 3.6 Hz, no frame dropped
    /// (the geometry thread keeps up; README, Performance).
    int cnn_threads = 2;
    /// kColor: the sensor's registered color image (organized frames; clouds fall back to
    /// kProjection); kProjection: the image rebuilt from the cloud (paper eq. 1).
    LabelSource label_source = LabelSource::kColor;
    /// Ceilings and floors horizontal, walls vertical, from the depth normals (a level camera).
    bool geometric_prior = true;
    LabelFusion fusion = LabelFusion::kCount;
    int image_width_px = 320;  ///< size of the segmented image (CRF and labels)
    int image_height_px = 240;
    bool crf = true;
    CrfMode crf_mode = CrfMode::kRgb;
    int crf_iterations = 5;
    // Kernel weights and widths (kRgb), chosen on real RGB-D frames at 320x240 (docs/crf.md):
    // the 3-D position kernel alone, so labels follow surfaces; the color kernels (densecrf's
    // 3 and 10) added nothing there and cost 25 ms a frame. 0 turns a kernel off.
    double crf_gaussian_weight = 0.0;
    double crf_bilateral_weight = 0.0;
    double crf_bilateral_sxy_px = 80.0;
    double crf_bilateral_srgb = 13.0;
    /// 3-D position kernel over the point behind each pixel (both modes); 0: off.
    double crf_position_weight = 5.0;
    double crf_position_sxy_px = 20.0;
    double crf_position_sxyz_m = 0.1;
  } perception;

  struct Realtime {
    bool enabled = false;
    double sensor_rate_hz = 30.0;  ///< replay rate of the dataset; 0: as fast as possible
    /// A keyframe at least every N frames (0: pose rule only). 5 at 30 Hz offers one every
    /// 167 ms, more often than the worker finishes one, so the worker never waits long.
    int keyframe_interval = 5;
    double keyframe_translation_m = 0.3;  ///< ... or when the sensor moved this far
    double keyframe_rotation_deg = 20.0;  ///< ... or turned this much since the last keyframe
    int queue_capacity = 4;               ///< frames waiting for geometry; older ones are dropped
  } realtime;

  struct Output {
    bool ply = true;
    bool octomap = true;
    MeshFormat mesh = MeshFormat::kGlb;
    bool acoustics = true;                   ///< acoustics.json
    bool render_map = true;                  ///< map_color.png, map_material.png
    std::vector<std::size_t> render_frames;  ///< frame panels (image, CNN, CRF) for these frames
    int render_width_px = 1280;
    int render_height_px = 960;
    double view_azimuth_deg = -60.0;
    double view_elevation_deg = 55.0;
  } output;

  struct Checkpoint {
    int every_frames = 50;  ///< write checkpoint.smap every N frames; 0: never
  } checkpoint;

  /// Range and consistency checks; the message names the key ("map.resolution_m: ...").
  [[nodiscard]] Status validate() const;
};

/// Parses YAML text (JSON too, its subset) over `base`: keys the text leaves out keep base's
/// values. Unknown keys, wrong types and out-of-range values are errors naming `source_name`, the
/// line and column, and the key.
[[nodiscard]] Expected<MapConfig> parseMapConfig(std::string_view yaml_text,
                                                 const std::string& source_name,
                                                 const MapConfig& base = MapConfig{});

/// Reads and parses a YAML file.
[[nodiscard]] Expected<MapConfig> loadMapConfig(const std::filesystem::path& path);

/// The config as YAML (every key), which parseMapConfig reads back to an equal config.
[[nodiscard]] std::string mapConfigToYaml(const MapConfig& config);

[[nodiscard]] std::string_view toString(CrfMode mode);
[[nodiscard]] std::string_view toString(MeshFormat format);
[[nodiscard]] Expected<CrfMode> parseCrfMode(std::string_view text);
[[nodiscard]] std::string_view toString(LabelSource source);
[[nodiscard]] Expected<LabelSource> parseLabelSource(std::string_view text);
[[nodiscard]] std::string_view toString(LabelFusion fusion);
[[nodiscard]] Expected<LabelFusion> parseLabelFusion(std::string_view text);
[[nodiscard]] Expected<MeshFormat> parseMeshFormat(std::string_view text);
[[nodiscard]] std::string_view toString(RayMode mode);
[[nodiscard]] Expected<RayMode> parseRayMode(std::string_view text);

}  // namespace sonomap::pipeline
