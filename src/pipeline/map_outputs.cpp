#include "sonomap/pipeline/map_outputs.hpp"

#include <chrono>

#include <fmt/format.h>

#include "sonomap/acoustics/material_database.hpp"
#include "sonomap/export/mesh_export.hpp"
#include "sonomap/export/octomap_compat.hpp"
#include "sonomap/export/octomap_export.hpp"
#include "sonomap/export/ply_export.hpp"
#include "sonomap/map/map_file.hpp"
#include "sonomap/render/annotate.hpp"
#include "sonomap/render/camera.hpp"
#include "sonomap/render/figures.hpp"

namespace sonomap::pipeline {
namespace {
using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}
}  // namespace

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

Expected<MapOutputs> writeMapOutputs(const map::VoxelMap& m, const MapConfig::Output& output,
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
  if (output.mesh != MeshFormat::kNone || output.acoustics) {
    auto db = acoustics::MaterialDatabase::loadDefault();
    if (!db) return db.error();
    const auto assignment = acoustics::MaterialAssignment::paperDefault();
    if (output.mesh != MeshFormat::kNone && !m.occupiedBounds()) {
      out.warnings.push_back("no surface mesh: the map has no occupied voxels");
    } else if (output.mesh != MeshFormat::kNone) {
      Status s = timed("mesh", [&]() -> Status {
        auto mesh = exporting::extractSurfaceMesh(m, assignment);
        if (!mesh) return mesh.error();
        return exporting::writeSurfaceMesh(*mesh, *db,
                                           file(fmt::format("map.{}", toString(output.mesh))));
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

}  // namespace sonomap::pipeline
