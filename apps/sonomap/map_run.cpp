#include "map_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "command.hpp"
#include "sonomap/export/mesh_export.hpp"
#include "sonomap/export/octomap_compat.hpp"
#include "sonomap/export/octomap_export.hpp"
#include "sonomap/export/ply_export.hpp"
#include "sonomap/map/map_file.hpp"
#include "sonomap/perception/label_mapping.hpp"
#include "sonomap/perception/model_manifest.hpp"
#include "sonomap/perception/rgbd_segmentation.hpp"
#include "sonomap/render/annotate.hpp"
#include "sonomap/render/camera.hpp"
#include "sonomap/render/figures.hpp"

namespace sonomap::app {
namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

}  // namespace

Expected<std::shared_ptr<PerceptionLabeling>> PerceptionLabeling::create(
    const pipeline::MapConfig::Perception& config, const std::string& command) {
  if (!config.enabled) return std::shared_ptr<PerceptionLabeling>();
  const std::string name = config.model.empty() ? perception::kDefaultModelName : config.model;
  auto info = perception::resolveModel(name, {userModelsDir()});
  if (!info && config.model.empty()) {
    std::fprintf(stderr,
                 "%s: warning: default model not available (%s); mapping geometry and color only "
                 "(pass --model, or --no-labels to silence this)\n",
                 command.c_str(), info.error().message.c_str());
    return std::shared_ptr<PerceptionLabeling>();
  }
  if (!info) return info.error();
  std::shared_ptr<PerceptionLabeling> labeling(new PerceptionLabeling());
  auto mapping =
      perception::loadLabelMappingFor(info->manifest.label_set, info->manifest.num_classes);
  if (!mapping) return mapping.error();
  labeling->mapping_ = std::move(*mapping);
  perception::OnnxSegmenterOptions seg_options;
  seg_options.num_threads = config.cnn_threads;
  // A model that does not match its manifest fails before the first frame, and the first (slow,
  // allocating) inference does not land on a real-time keyframe.
  seg_options.validate_on_load = true;
  auto segmenter = perception::createOnnxSegmenter(*info, seg_options);
  if (!segmenter) return segmenter.error();
  labeling->segmenter_ = std::move(*segmenter);
  auto& o = labeling->options_;
  o.projection.width_px = config.image_width_px;
  o.projection.height_px = config.image_height_px;
  o.use_geometric_prior = config.geometric_prior;
  o.use_crf = config.crf;
  o.crf.crf.iterations = config.crf_iterations;
  o.crf.crf.gaussian_compat = static_cast<float>(config.crf_gaussian_weight);
  o.crf.crf.bilateral_compat = static_cast<float>(config.crf_bilateral_weight);
  o.crf.crf.bilateral_sxy_px = static_cast<float>(config.crf_bilateral_sxy_px);
  o.crf.crf.bilateral_srgb = static_cast<float>(config.crf_bilateral_srgb);
  o.crf.crf.position_weight = static_cast<float>(config.crf_position_weight);
  o.crf.crf.position_sxy_px = static_cast<float>(config.crf_position_sxy_px);
  o.crf.crf.position_sxyz_m = static_cast<float>(config.crf_position_sxyz_m);
  labeling->label_source_ = config.label_source;
  labeling->fusion_ = config.fusion;
  o.crf.crf.pairwise = config.crf_mode == pipeline::CrfMode::kLab
                           ? perception::CrfPairwise::kLabBell
                           : perception::CrfPairwise::kRgbBilateral;
  labeling->model_name_ = info->manifest.name;
  return labeling;
}

std::string PerceptionLabeling::description() const {
  // The kernels that are on (weight > 0), so the line says what actually runs.
  std::string crf = "no CRF";
  if (options_.use_crf) {
    const perception::DenseCrfOptions& k = options_.crf.crf;
    std::vector<std::string> kernels;
    if (k.pairwise == perception::CrfPairwise::kLabBell) {
      if (k.lab_weight > 0.0f) kernels.emplace_back("CIELAB (Bell et al.)");
    } else {
      if (k.gaussian_compat > 0.0f) kernels.emplace_back("smoothness");
      if (k.bilateral_compat > 0.0f) kernels.emplace_back("RGB appearance");
    }
    if (k.position_weight > 0.0f) kernels.emplace_back("3-D position");
    crf = "dense CRF (" +
          (kernels.empty() ? std::string("no kernels")
                           : fmt::format("{}", fmt::join(kernels, " + "))) +
          ")";
  }
  if (options_.use_geometric_prior) crf = "geometric prior, " + crf;
  if (fusion_ == pipeline::LabelFusion::kConfidence) crf += ", confidence-weighted fusion";
  const char* image = label_source_ == pipeline::LabelSource::kColor
                          ? "segmentations of the sensor's color images (clouds: rebuilt by "
                            "projection)"
                          : "images rebuilt from the cloud";
  return fmt::format("{} on {}x{} {}, {}", model_name_, options_.projection.width_px,
                     options_.projection.height_px, image, crf);
}

Expected<Image<std::uint8_t>> PerceptionLabeling::networkLabels(const Image<Rgb8>& image) {
  std::lock_guard lock(mutex_);
  auto seg = perception::segmentCategories(*segmenter_, image, mapping_, options_.categories);
  if (!seg) return seg.error();
  return std::move(seg->labels);
}

perception::PerceptionTimes PerceptionLabeling::totals() const {
  std::lock_guard lock(mutex_);
  return totals_;
}
std::size_t PerceptionLabeling::frames() const {
  std::lock_guard lock(mutex_);
  return frames_;
}
std::vector<std::string> PerceptionLabeling::figuresWritten() const {
  std::lock_guard lock(mutex_);
  return figures_;
}

Status PerceptionLabeling::label(const Frame& frame, PointCloud& cloud_S, bool figure,
                                 const std::filesystem::path& frames_dir) {
  std::unique_lock lock(mutex_);  // one network; the totals
  perception::CloudSegmentationOptions options = options_;
  options.keep_before_crf = figure;
  // Organized frames (color image + pixel index) are labelled from the camera image itself
  // unless the projection path is asked for; unorganized clouds always go through eq. (1).
  const bool organized = !frame.color.empty() && cloud_S.pixel_index.size() == cloud_S.size();
  auto result =
      label_source_ == pipeline::LabelSource::kColor && organized
          ? perception::segmentColorImage(cloud_S, frame.color, frame.depth_m, frame.intrinsics,
                                          *segmenter_, mapping_, options)
          : perception::segmentCloud(cloud_S, frame.intrinsics, *segmenter_, mapping_, options);
  if (!result) return makeError("frame {}: {}", frame.index, result.error().message);
  if (fusion_ == pipeline::LabelFusion::kConfidence) {
    // 1 + 15 x confidence: a confident label outvotes up to 16 unsure ones in its voxel.
    cloud_S.label_weights.resize(cloud_S.size());
    for (std::size_t i = 0; i < cloud_S.size(); ++i) {
      const float c = std::clamp(result->point_confidence[i], 0.0f, 1.0f);
      cloud_S.label_weights[i] = static_cast<std::uint8_t>(1 + std::lround(15.0f * c));
    }
  }
  const auto& t = result->times;
  totals_.projection_ms += t.projection_ms;
  totals_.hole_filling_ms += t.hole_filling_ms;
  totals_.cnn_ms += t.cnn_ms;
  totals_.crf_ms += t.crf_ms;
  totals_.labeling_ms += t.labeling_ms;
  ++frames_;
  if (!figure) return {};
  render::FramePanelOptions panel;
  panel.title = fmt::format("frame {} ({})", frame.index, model_name_);
  if (organized && label_source_ == pipeline::LabelSource::kColor) {
    panel.image_label = "(a) the sensor's color image";
  }
  if (options_.use_geometric_prior) panel.before_label = "(b) CNN + geometric prior";
  auto image =
      render::renderFramePanels(result->image, result->before_crf ? &*result->before_crf : nullptr,
                                result->segmentation, panel);
  if (!image) return makeError("frame {}: figure: {}", frame.index, image.error().message);
  const std::string name = fmt::format("frame_{:06d}.png", frame.index);
  std::error_code ec;
  std::filesystem::create_directories(frames_dir, ec);
  if (Status s = render::writePng(*image, frames_dir / name); !s) return s;
  figures_.push_back((frames_dir.filename() / name).string());
  return {};
}

pipeline::CloudLabeler PerceptionLabeling::labeler(std::set<std::size_t> render_frames,
                                                   std::filesystem::path frames_dir) {
  return [this, render_frames = std::move(render_frames), frames_dir = std::move(frames_dir)](
             const Frame& frame, PointCloud& cloud_S) -> Status {
    return label(frame, cloud_S, render_frames.contains(frame.index), frames_dir);
  };
}

std::vector<std::string> mapOutputNames() {
  return {
      "map.smap",       "map.ply",       "map_material.ply", "map.ot",      "map_material.ot",
      "map.glb",        "map.gltf",      "map.obj",          "map.mtl",     "map.materials.json",
      "acoustics.json", "map_color.png", "map_material.png", "config.yaml", "frames/frame_*.png"};
}

Eigen::Vector3d sceneUp(const Eigen::Vector3d& camera_up_sum_W) {
  const double n = camera_up_sum_W.norm();
  return n > 1e-6 ? Eigen::Vector3d(camera_up_sum_W / n) : Eigen::Vector3d::UnitZ();
}

Expected<MapOutputs> writeMapOutputs(const map::VoxelMap& m,
                                     const pipeline::MapConfig::Output& output,
                                     const std::filesystem::path& dir,
                                     const Eigen::Vector3d& up_W) {
  MapOutputs out;
  const auto timed = [&out](const std::string& what, const auto& write) -> Status {
    const auto start = Clock::now();
    Status s = write();
    out.seconds.emplace_back(what, secondsSince(start));
    return s;
  };
  const auto file = [&out, &dir](const std::string& name) {
    out.files.push_back(name);
    return dir / name;
  };
  if (Status s = timed("map.smap", [&] { return map::saveMap(m, file("map.smap")); }); !s) {
    return s.error();
  }
  if (output.ply) {
    Status s = timed("PLY", [&]() -> Status {
      using exporting::PlyEncoding;
      if (Status r =
              exporting::exportPly(m, file("map.ply"), {PlyEncoding::kBinaryLittleEndian, false});
          !r) {
        return r;
      }
      return exporting::exportPly(m, file("map_material.ply"),
                                  {PlyEncoding::kBinaryLittleEndian, true});
    });
    if (!s) return s.error();
  }
  // OctoMap keys are 16-bit: a map far from the origin or very fine cannot be written as .ot.
  const bool fits_octomap = !output.octomap || exporting::fitsOctomapKeys(m);
  if (!fits_octomap) {
    out.warnings.push_back(
        fmt::format("map.ot not written: the map reaches beyond OctoMap's key range (+-32768 "
                    "voxels, +-{:.0f} m at {} m) from the origin",
                    exporting::kOctomapKeyOffset * m.resolution_m(), m.resolution_m()));
  }
  if (output.octomap && fits_octomap) {
    Status s = timed("OctoMap .ot", [&]() -> Status {
      using exporting::OctomapColoring;
      if (Status r = exporting::exportOctomap(m, file("map.ot"), {OctomapColoring::kRgb, true});
          !r) {
        return r;
      }
      return exporting::exportOctomap(m, file("map_material.ot"),
                                      {OctomapColoring::kMaterial, true});
    });
    if (!s) return s.error();
  }
  if (output.mesh != pipeline::MeshFormat::kNone || output.acoustics) {
    auto db = acoustics::MaterialDatabase::loadDefault();
    if (!db) return db.error();
    const auto assignment = acoustics::MaterialAssignment::paperDefault();
    if (output.mesh != pipeline::MeshFormat::kNone && !m.occupiedBounds()) {
      out.warnings.push_back("no surface mesh: the map has no occupied voxels");
    } else if (output.mesh != pipeline::MeshFormat::kNone) {
      Status s = timed("mesh", [&]() -> Status {
        auto mesh = exporting::extractSurfaceMesh(m, assignment);
        if (!mesh) return mesh.error();
        return exporting::writeSurfaceMesh(
            *mesh, *db, file(fmt::format("map.{}", pipeline::toString(output.mesh))));
      });
      if (!s) return s.error();
    }
    if (output.acoustics) {
      // A map without materials (--no-labels) has no acoustics: say so, keep the other outputs.
      auto report = acoustics::analyzeRoom(m, *db, assignment);
      if (!report) {
        out.warnings.push_back("acoustics.json not written: " + report.error().message);
      } else {
        out.report = std::move(*report);
        Status s = timed("acoustics.json", [&]() -> Status {
          return acoustics::writeReportJson(*out.report, file("acoustics.json"));
        });
        if (!s) return s.error();
      }
    }
  }
  if (output.render_map && !m.occupiedBounds()) {
    out.warnings.push_back("no map renders: the map has no occupied voxels");
  } else if (output.render_map) {
    Status s = timed("renders", [&]() -> Status {
      for (const auto mode : {render::MapColoring::kColor, render::MapColoring::kMaterial}) {
        render::MapFigureOptions figure;
        figure.view.mode = mode;
        figure.view.up_W = up_W;
        render::OrbitView orbit;
        orbit.azimuth_deg = output.view_azimuth_deg;
        orbit.elevation_deg = output.view_elevation_deg;
        auto camera = render::defaultMapCamera(m, output.render_width_px, output.render_height_px,
                                               orbit, figure.view);
        if (!camera) return camera.error();
        auto image = render::renderMapFigure(m, *camera, figure);
        if (!image) return image.error();
        const char* name =
            mode == render::MapColoring::kColor ? "map_color.png" : "map_material.png";
        if (Status r = render::writePng(*image, file(name)); !r) return r;
      }
      return {};
    });
    if (!s) return s.error();
  }
  return out;
}

std::size_t peakResidentBytes() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stoull(line.substr(6)) * 1024;  // kB
  }
  return 0;
}

}  // namespace sonomap::app
