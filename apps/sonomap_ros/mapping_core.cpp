#include "mapping_core.hpp"

#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "sonomap/acoustics/material_database.hpp"
#include "sonomap/acoustics/room_acoustics.hpp"
#include "sonomap/core/atomic_file.hpp"
#include "sonomap/core/category.hpp"
#include "sonomap/core/transform.hpp"
#include "sonomap/io/ros_image.hpp"
#include "sonomap/pipeline/map_outputs.hpp"
#include "sonomap/pipeline/mapping_session.hpp"
#include "sonomap/pipeline/perception_labeling.hpp"

namespace sonomap::ros_node {

std::vector<std::array<std::uint8_t, 3>> categoryColors() {
  std::vector<std::array<std::uint8_t, 3>> colors;
  for (const Rgb8& c : kCategoryColors) colors.push_back({c.r, c.g, c.b});
  return colors;
}

struct MappingCore::Impl {
  pipeline::MapConfig config;
  mutable std::mutex mutex;  // everything below
  std::unique_ptr<pipeline::MappingSession> session;
  Eigen::Vector3d camera_up_sum_W = Eigen::Vector3d::Zero();
  std::size_t added = 0;
  std::string failed;

  Status newSession(std::string* summary) {
    std::string warning;
    auto s = pipeline::MappingSession::create(config, {}, &warning);
    if (!s) return s.error();
    session = std::move(*s);
    camera_up_sum_W.setZero();
    added = 0;
    failed.clear();
    if (summary != nullptr) {
      *summary = fmt::format(
          "{:.3f} m voxels, {}, labels {}{}", config.map.resolution_m,
          config.realtime.enabled ? "real time (keyframes labelled, late frames dropped)"
                                  : "every frame labelled and integrated",
          session->labeling() ? "from " + session->labeling()->description() : "off",
          warning.empty() ? "" : " (" + warning + ")");
    }
    return {};
  }

  FrameResult add(Frame frame, std::string* message) {
    std::lock_guard lock(mutex);
    if (!failed.empty()) {
      *message = failed;
      return FrameResult::kStopped;
    }
    frame.index = added;
    const Eigen::Vector3d up = -frame.T_W_S.linear().col(1);
    if (Status s = session->addFrame(std::move(frame)); !s) {
      failed = s.error().message;
      *message = failed;
      return FrameResult::kStopped;
    }
    ++added;
    camera_up_sum_W += up;
    return FrameResult::kAdded;
  }
};

namespace {

io::RosImageView viewOf(const ImageData& d) {
  return {d.width, d.height, d.encoding, d.big_endian, d.step, {d.data, d.size}};
}

Expected<Transform> transformOf(const Pose& p, const std::string& source) {
  return rigidTransformFromQuaternion(Eigen::Vector3d(p.x, p.y, p.z),
                                      Eigen::Quaterniond(p.qw, p.qx, p.qy, p.qz),
                                      source + ": TF pose");
}

Expected<PinholeIntrinsics> intrinsicsOf(const CameraModel& c, int width_px, int height_px,
                                         const std::string& source) {
  if ((c.width_px != 0 && c.width_px != width_px) ||
      (c.height_px != 0 && c.height_px != height_px)) {
    return makeError("{}: camera_info is for {}x{} images, the depth image is {}x{}", source,
                     c.width_px, c.height_px, width_px, height_px);
  }
  const PinholeIntrinsics K{width_px, height_px, c.fx_px, c.fy_px, c.cx_px, c.cy_px};
  if (!(K.fx_px > 0 && K.fy_px > 0 && std::isfinite(K.fx_px) && std::isfinite(K.fy_px) &&
        std::isfinite(K.cx_px) && std::isfinite(K.cy_px))) {
    return makeError("{}: camera_info K has fx {} fy {} (not calibrated)", source, K.fx_px,
                     K.fy_px);
  }
  return K;
}

}  // namespace

MappingCore::MappingCore(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MappingCore::~MappingCore() = default;

std::unique_ptr<MappingCore> MappingCore::create(const std::string& yaml, const std::string& source,
                                                 const std::string& base_path, std::string* error,
                                                 std::string* summary) {
  auto impl = std::make_unique<Impl>();
  pipeline::MapConfig base;
  base.realtime.enabled = true;  // a live sensor: keyframes labelled, late frames dropped
  if (!base_path.empty()) {
    auto loaded = pipeline::loadMapConfig(base_path);
    if (!loaded) {
      *error = loaded.error().message;
      return nullptr;
    }
    base = *loaded;
  }
  if (!yaml.empty()) {
    auto parsed = pipeline::parseMapConfig(yaml, source, base);
    if (!parsed) {
      *error = parsed.error().message;
      return nullptr;
    }
    base = *parsed;
  }
  if (Status s = base.validate(); !s) {
    *error = s.error().message;
    return nullptr;
  }
  impl->config = base;
  if (Status s = impl->newSession(summary); !s) {
    *error = s.error().message;
    return nullptr;
  }
  return std::unique_ptr<MappingCore>(new MappingCore(std::move(impl)));
}

FrameResult MappingCore::addRgbd(const ImageData& depth_msg, const ImageData& color_msg,
                                 const CameraModel& camera, const Pose& T_W_S, double stamp_s,
                                 const std::string& source, std::string* message) {
  auto depth = io::depthFromRosImage(viewOf(depth_msg), source);
  if (!depth) {
    *message = depth.error().message;
    return FrameResult::kBadInput;
  }
  auto color = io::colorFromRosImage(viewOf(color_msg), source + " (color)");
  if (!color) {
    *message = color.error().message;
    return FrameResult::kBadInput;
  }
  if (color->width() != depth->width() || color->height() != depth->height()) {
    *message = fmt::format(
        "{}: color image is {}x{}, depth {}x{} (depth must be registered to "
        "color)",
        source, color->width(), color->height(), depth->width(), depth->height());
    return FrameResult::kBadInput;
  }
  auto K = intrinsicsOf(camera, depth->width(), depth->height(), source);
  auto T = transformOf(T_W_S, source);
  if (!K || !T) {
    *message = (!K ? K.error() : T.error()).message;
    return FrameResult::kBadInput;
  }
  Frame frame;
  frame.timestamp_s = stamp_s;
  frame.source = source;
  frame.T_W_S = *T;
  frame.intrinsics = *K;
  frame.depth_m = std::move(*depth);
  frame.color = std::move(*color);
  return impl_->add(std::move(frame), message);
}

FrameResult MappingCore::addCloud(const CloudData& msg, const CameraModel* camera,
                                  const Pose& T_W_S, double stamp_s, const std::string& source,
                                  std::string* message) {
  std::vector<io::RosPointField> fields;
  for (const CloudField& f : msg.fields) fields.push_back({f.name, f.offset, f.datatype, f.count});
  auto cloud = io::cloudFromRosPointCloud2({msg.width,
                                            msg.height,
                                            fields,
                                            msg.big_endian,
                                            msg.point_step,
                                            msg.row_step,
                                            {msg.data, msg.size}},
                                           source);
  if (!cloud) {
    *message = cloud.error().message;
    return FrameResult::kBadInput;
  }
  auto T = transformOf(T_W_S, source);
  if (!T) {
    *message = T.error().message;
    return FrameResult::kBadInput;
  }
  Frame frame;
  frame.timestamp_s = stamp_s;
  frame.source = source;
  frame.T_W_S = *T;
  if (camera != nullptr) {
    auto K = intrinsicsOf(*camera, camera->width_px, camera->height_px, source);
    if (!K) {
      *message = K.error().message;
      return FrameResult::kBadInput;
    }
    frame.intrinsics = *K;
  }
  frame.cloud_S = std::move(*cloud);
  return impl_->add(std::move(frame), message);
}

OccupiedVoxels MappingCore::occupied() const {
  map::VoxelMap map = [&] {
    std::lock_guard lock(impl_->mutex);
    return impl_->session->snapshot();
  }();
  OccupiedVoxels out;
  out.resolution_m = map.options().resolution_m;
  map.forEachOccupied([&](const map::VoxelView& v) {
    const Eigen::Vector3d c = map.centerOf(v.key);
    out.centers_m.insert(out.centers_m.end(), {static_cast<float>(c.x()), static_cast<float>(c.y()),
                                               static_cast<float>(c.z())});
    const Rgb8 color = v.color();
    out.rgb.insert(out.rgb.end(), {color.r, color.g, color.b});
    out.material.push_back(v.material());
    out.confidence.push_back(v.confidence());
  });
  return out;
}

bool MappingCore::acousticsJson(std::string* json, std::string* message) const {
  map::VoxelMap map = [&] {
    std::lock_guard lock(impl_->mutex);
    return impl_->session->snapshot();
  }();
  auto db = acoustics::MaterialDatabase::loadDefault();
  if (!db) {
    *message = db.error().message;
    return false;
  }
  auto report = acoustics::analyzeRoom(map, *db, acoustics::MaterialAssignment::paperDefault());
  if (!report) {
    *message = report.error().message;
    return false;
  }
  *json = acoustics::reportToJson(*report, 0);
  return true;
}

bool MappingCore::save(const std::string& dir, std::string* message) const {
  map::VoxelMap map(map::MapOptions{});
  Eigen::Vector3d up_sum;
  {
    std::lock_guard lock(impl_->mutex);
    map = impl_->session->snapshot();
    up_sum = impl_->camera_up_sum_W;
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    *message = fmt::format("{}: cannot create the folder: {}", dir, ec.message());
    return false;
  }
  auto outputs =
      pipeline::writeMapOutputs(map, impl_->config.output, dir, pipeline::sceneUp(up_sum));
  if (!outputs) {
    *message = outputs.error().message;
    return false;
  }
  const Status config = writeFileAtomically(std::filesystem::path(dir) / "config.yaml",
                                            [&](std::ostream& out) -> Status {
                                              out << pipeline::mapConfigToYaml(impl_->config);
                                              return {};
                                            });
  if (!config) {
    *message = config.error().message;
    return false;
  }
  *message = fmt::format("wrote {} files into {}", outputs->files.size() + 1, dir);
  return true;
}

bool MappingCore::reset(std::string* message) {
  std::lock_guard lock(impl_->mutex);
  (void)impl_->session->finish();  // stops its threads; the old map is dropped
  if (Status s = impl_->newSession(nullptr); !s) {
    *message = s.error().message;
    return false;
  }
  *message = "map cleared";
  return true;
}

bool MappingCore::finish(const std::string& dir, std::string* message) {
  std::lock_guard lock(impl_->mutex);
  auto stats = impl_->session->finish();
  if (!stats) {
    *message = stats.error().message;
    return false;
  }
  if (dir.empty()) {
    *message = fmt::format("{} frames integrated", stats->frames_integrated);
    return true;
  }
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    *message = fmt::format("{}: cannot create the folder: {}", dir, ec.message());
    return false;
  }
  auto outputs = impl_->session->writeOutputs(dir);
  if (!outputs) {
    *message = outputs.error().message;
    return false;
  }
  *message = fmt::format("{} frames integrated; wrote {} files into {}", stats->frames_integrated,
                         outputs->files.size(), dir);
  return true;
}

double MappingCore::resolutionM() const { return impl_->config.map.resolution_m; }

std::size_t MappingCore::framesAdded() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->added;
}

}  // namespace sonomap::ros_node
