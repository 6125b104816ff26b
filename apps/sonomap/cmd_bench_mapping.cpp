// `sonomap bench mapping`: this map against OctoMap's insertPointCloud on the same clouds, in one
// process: median/min/max ms per frame (wall clock, and process CPU time, which a loaded machine
// distorts less), occupied-voxel IoU, memory per occupied voxel, the load average around the run.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <thread>

#include <time.h>

#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>
#include <nlohmann/json.hpp>

#include "command.hpp"
#include "sonomap/export/octomap_compat.hpp"
#include "sonomap/io/frame_source.hpp"
#include "sonomap/pipeline/geometry_mapping.hpp"

namespace sonomap::app {
namespace {

struct BenchMappingArgs {
  std::string dataset;
  double resolution_m = 0.05;
  std::string frames = "0:50";
  int stride_px = 1;
  int threads = 1;
  double min_depth_m = 0.1;
  double max_depth_m = 4.0;
  double max_range_m = -1.0;
  bool skip_discretize = false;
  bool geometry_only = false;
  std::vector<int> rays_per_voxel{0};
};

struct Timing {
  double median_ms = 0, min_ms = 0, max_ms = 0, mean_ms = 0;
};

Timing summarize(std::vector<double> ms) {
  std::sort(ms.begin(), ms.end());
  Timing t;
  t.min_ms = ms.front();
  t.max_ms = ms.back();
  t.median_ms =
      ms.size() % 2 ? ms[ms.size() / 2] : 0.5 * (ms[ms.size() / 2 - 1] + ms[ms.size() / 2]);
  for (double v : ms) t.mean_ms += v / static_cast<double>(ms.size());
  return t;
}

double processCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}

// Wall-clock ms of f(); its process CPU ms are appended to `cpu_ms`.
template <typename F>
double timeMs(F&& f, std::vector<double>& cpu_ms) {
  const double cpu_start = processCpuMs();
  const auto start = std::chrono::steady_clock::now();
  f();
  const double wall =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  cpu_ms.push_back(processCpuMs() - cpu_start);
  return wall;
}

std::string loadAverage() {
  std::ifstream in("/proc/loadavg");
  double a = 0, b = 0, c = 0;
  in >> a >> b >> c;
  char text[64];
  std::snprintf(text, sizeof text, "%.2f %.2f %.2f", a, b, c);
  return in ? text : "unknown";
}

const char* modeName(int rays_per_voxel) {
  switch (rays_per_voxel) {
    case 0:
      return "exact";
    case 1:
      return "voxel";
    default:
      return "octant";
  }
}

map::RaySubsampling subsamplingOf(int rays_per_voxel) {
  switch (rays_per_voxel) {
    case 0:
      return map::RaySubsampling::kNone;
    case 1:
      return map::RaySubsampling::kPerEndpointVoxel;
    default:
      return map::RaySubsampling::kPerEndpointOctant;
  }
}

// Occupied-voxel IoU of a VoxelMap against an OcTree's occupied keys.
double occupiedIou(const map::VoxelMap& ours, std::size_t ours_occupied,
                   const std::vector<map::VoxelKey>& theirs) {
  std::size_t both = 0;
  for (const auto& k : theirs) both += ours.occupancyAt(k) == map::Occupancy::kOccupied ? 1 : 0;
  return static_cast<double>(both) / static_cast<double>(ours_occupied + theirs.size() - both);
}

// OctoMap's ColorOcTree with the tree structure of `tree` (its memoryUsage() formula with
// ColorOcTreeNode): a lower bound, since color differences can only prevent pruning.
std::size_t colorTreeBytes(const octomap::OcTree& tree) {
  const std::size_t nodes = tree.size();
  const std::size_t leaves = tree.getNumLeafNodes();
  return sizeof(octomap::ColorOcTree) + nodes * sizeof(octomap::ColorOcTreeNode) +
         (nodes - leaves) * 8 * sizeof(void*);
}

struct ModeResult {
  int rays_per_voxel = 0;
  Timing wall, cpu;
  map::MapStats stats;
  double iou_exact = 0.0;
  double iou_discretize = -1.0;  // < 0: OctoMap discretize not run
};

void runBenchMapping(const BenchMappingArgs& args) {
  map::MapOptions map_options;
  map_options.resolution_m = args.resolution_m;
  orFail(map_options.validate());
  for (const int r : args.rays_per_voxel) {
    if (r != 0 && r != 1 && r != 8) {
      fail(makeError("--rays-per-voxel {}: expected 0 (exact), 1 (voxel) or 8 (octant)", r));
    }
  }
  if (!std::isfinite(args.max_range_m))
    fail(makeError("--max-range {}: must be finite (<= 0: off), as map.max_range_m",
                   args.max_range_m));
  const FrameRange requested = orFail(parseFrameRange(args.frames));
  auto source = orFail(io::openDataset(args.dataset));
  const FrameRange range = orFail(pipeline::clipRange(requested, source->size()));
  io::CloudOptions cloud_options;
  cloud_options.stride_px = args.stride_px;
  cloud_options.min_depth_m = args.min_depth_m;
  cloud_options.max_depth_m = args.max_depth_m;

  // Same clouds for everyone: decoded once, before any timing.
  std::vector<pipeline::WorldScan> scans;
  std::vector<octomap::Pointcloud> octo_clouds;
  std::size_t total_points = 0;
  for (std::size_t i = range.first; i < range.last; ++i) {
    const Frame frame = orFail(source->read(i));
    pipeline::WorldScan scan = orFail(pipeline::frameToWorldScan(frame, cloud_options));
    if (args.geometry_only) scan.cloud_W.colors.clear();  // as OctoMap's OcTree: no colors
    octomap::Pointcloud pc;
    pc.reserve(scan.cloud_W.size());
    for (const auto& p : scan.cloud_W.points) pc.push_back(p.x(), p.y(), p.z());
    total_points += scan.cloud_W.size();
    octo_clouds.push_back(std::move(pc));
    scans.push_back(std::move(scan));
  }
  const std::size_t n = scans.size();
  std::fprintf(
      stderr, "bench mapping: %zu frames, %.0f points/frame, resolution %.3f m, %d thread(s)\n", n,
      static_cast<double>(total_points) / static_cast<double>(n), args.resolution_m, args.threads);

  const std::string load_before = loadAverage();
  std::vector<ModeResult> results;
  std::vector<map::VoxelMap> maps;
  for (const int rays_per_voxel : args.rays_per_voxel) {
    map::IntegrationOptions integration;
    integration.threads = args.threads;
    integration.max_range_m = args.max_range_m;
    integration.ray_subsampling = subsamplingOf(rays_per_voxel);
    map::VoxelMap ours(map_options);
    std::vector<double> wall_ms, cpu_ms;
    for (const auto& s : scans) {
      wall_ms.push_back(
          timeMs([&] { ours.integrateScan(s.origin_W, s.cloud_W, integration); }, cpu_ms));
    }
    ModeResult r;
    r.rays_per_voxel = rays_per_voxel;
    r.wall = summarize(wall_ms);
    r.cpu = summarize(cpu_ms);
    r.stats = ours.stats();
    results.push_back(r);
    maps.push_back(std::move(ours));
  }

  auto tree = exporting::makeOcTree(map_options);
  std::vector<double> octo_ms, octo_cpu_ms;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& o = scans[i].origin_W;
    octo_ms.push_back(timeMs(
        [&] {
          tree->insertPointCloud(octo_clouds[i], octomap::point3d(o.x(), o.y(), o.z()),
                                 args.max_range_m, false, false);
        },
        octo_cpu_ms));
    std::fprintf(stderr, "\roctomap: frame %zu/%zu", i + 1, n);
  }
  std::fprintf(stderr, "\n");
  std::vector<double> octo_disc_ms, octo_disc_cpu_ms;
  auto tree_disc = exporting::makeOcTree(map_options);
  if (!args.skip_discretize) {
    for (std::size_t i = 0; i < n; ++i) {
      const auto& o = scans[i].origin_W;
      octo_disc_ms.push_back(timeMs(
          [&] {
            tree_disc->insertPointCloud(octo_clouds[i], octomap::point3d(o.x(), o.y(), o.z()),
                                        args.max_range_m, false, true);
          },
          octo_disc_cpu_ms));
    }
  }
  const std::string load_after = loadAverage();

  const auto theirs = exporting::octomapOccupiedKeys(*tree);
  std::vector<map::VoxelKey> theirs_disc;
  if (!args.skip_discretize) theirs_disc = exporting::octomapOccupiedKeys(*tree_disc);
  for (std::size_t m = 0; m < results.size(); ++m) {
    ModeResult& r = results[m];
    r.iou_exact = occupiedIou(maps[m], r.stats.occupied_voxels, theirs);
    if (!args.skip_discretize)
      r.iou_discretize = occupiedIou(maps[m], r.stats.occupied_voxels, theirs_disc);
  }
  const double octo_bpv =
      static_cast<double>(colorTreeBytes(*tree)) / static_cast<double>(theirs.size());
  const double octo_disc_bpv = args.skip_discretize
                                   ? 0.0
                                   : static_cast<double>(colorTreeBytes(*tree_disc)) /
                                         static_cast<double>(theirs_disc.size());

  const Timing t_octo = summarize(octo_ms), c_octo = summarize(octo_cpu_ms);
  Timing t_disc, c_disc;
  if (!octo_disc_ms.empty()) {
    t_disc = summarize(octo_disc_ms);
    c_disc = summarize(octo_disc_cpu_ms);
  }
  std::printf("machine: %s, %u hardware threads\n", cpuModelName().c_str(),
              std::thread::hardware_concurrency());
  std::printf("%-30s %9s %9s %9s %9s %10s %10s %10s %8s\n", "ms per frame", "median", "min", "max",
              "CPU med", "occupied", "IoU exact", "IoU discr", "B/occ");
  for (const ModeResult& r : results) {
    const std::string name = std::string("sonomap ") + modeName(r.rays_per_voxel) + " (" +
                             std::to_string(r.rays_per_voxel) + "/voxel)";
    std::printf(
        "%-30s %9.2f %9.2f %9.2f %9.2f %10zu %10.5f %10.5f %8.1f\n", name.c_str(), r.wall.median_ms,
        r.wall.min_ms, r.wall.max_ms, r.cpu.median_ms, r.stats.occupied_voxels, r.iou_exact,
        r.iou_discretize,
        static_cast<double>(r.stats.memory_bytes) / static_cast<double>(r.stats.occupied_voxels));
  }
  std::printf("%-30s %9.2f %9.2f %9.2f %9.2f %10zu %10s %10s %8.1f\n", "octomap (discretize off)",
              t_octo.median_ms, t_octo.min_ms, t_octo.max_ms, c_octo.median_ms, theirs.size(), "",
              "", octo_bpv);
  if (!octo_disc_ms.empty()) {
    std::printf("%-30s %9.2f %9.2f %9.2f %9.2f %10zu %10s %10s %8.1f\n", "octomap (discretize on)",
                t_disc.median_ms, t_disc.min_ms, t_disc.max_ms, c_disc.median_ms,
                theirs_disc.size(), "", "", octo_disc_bpv);
  }
  for (const ModeResult& r : results) {
    std::printf(
        "sonomap %s: speedup vs discretize off %.1fx (CPU %.1fx), vs discretize on %.1fx (CPU "
        "%.1fx); scratch %.1f MiB\n",
        modeName(r.rays_per_voxel), t_octo.median_ms / r.wall.median_ms,
        c_octo.median_ms / r.cpu.median_ms,
        octo_disc_ms.empty() ? 0.0 : t_disc.median_ms / r.wall.median_ms,
        octo_disc_ms.empty() ? 0.0 : c_disc.median_ms / r.cpu.median_ms,
        static_cast<double>(r.stats.scratch_bytes) / (1024.0 * 1024.0));
  }
  std::printf("load average: before %s, after %s\n", load_before.c_str(), load_after.c_str());
  std::printf(
      "bytes per occupied voxel (B/occ): sonomap memoryBytes() (every layer, color + histogram "
      "included; scratch not), octomap ColorOcTree of the same tree (lower bound)\n");

  // The first mode also fills the flat keys of earlier versions of this report.
  const ModeResult& first = results.front();
  nlohmann::json j;
  j["benchmark"] = "mapping";
  j["dataset"] = args.dataset;
  j["frames"] = n;
  j["points_per_frame"] = static_cast<double>(total_points) / static_cast<double>(n);
  j["resolution_m"] = args.resolution_m;
  j["threads"] = args.threads;
  j["geometry_only"] = args.geometry_only;
  j["rays_per_endpoint_voxel"] = first.rays_per_voxel;
  j["ours_ms_per_frame"] = first.wall.median_ms;
  j["ours_ms_min"] = first.wall.min_ms;
  j["ours_ms_max"] = first.wall.max_ms;
  j["octomap_ms_per_frame"] = t_octo.median_ms;
  j["octomap_ms_min"] = t_octo.min_ms;
  j["octomap_ms_max"] = t_octo.max_ms;
  j["octomap_cpu_ms_per_frame"] = c_octo.median_ms;
  j["octomap_discretize_ms_per_frame"] =
      octo_disc_ms.empty() ? nullptr : nlohmann::json(t_disc.median_ms);
  j["octomap_discretize_cpu_ms_per_frame"] =
      octo_disc_ms.empty() ? nullptr : nlohmann::json(c_disc.median_ms);
  j["speedup"] = t_octo.median_ms / first.wall.median_ms;
  j["ours_cpu_ms_per_frame"] = first.cpu.median_ms;
  j["speedup_cpu"] = c_octo.median_ms / first.cpu.median_ms;
  j["load_average_before"] = load_before;
  j["load_average_after"] = load_after;
  j["occupied_iou"] = first.iou_exact;
  j["ours_occupied_voxels"] = first.stats.occupied_voxels;
  j["octomap_occupied_voxels"] = theirs.size();
  j["octomap_discretize_occupied_voxels"] = theirs_disc.size();
  j["ours_bytes_per_occupied_voxel"] = static_cast<double>(first.stats.memory_bytes) /
                                       static_cast<double>(first.stats.occupied_voxels);
  j["octomap_bytes_per_occupied_voxel"] = octo_bpv;
  j["octomap_discretize_bytes_per_occupied_voxel"] = octo_disc_bpv;
  nlohmann::json modes = nlohmann::json::array();
  for (const ModeResult& r : results) {
    modes.push_back({
        {"rays", modeName(r.rays_per_voxel)},
        {"rays_per_endpoint_voxel", r.rays_per_voxel},
        {"ms_per_frame", r.wall.median_ms},
        {"cpu_ms_per_frame", r.cpu.median_ms},
        {"occupied_voxels", r.stats.occupied_voxels},
        {"occupied_iou_vs_octomap", r.iou_exact},
        {"occupied_iou_vs_octomap_discretize",
         r.iou_discretize < 0 ? nlohmann::json(nullptr) : nlohmann::json(r.iou_discretize)},
        {"memory_bytes", r.stats.memory_bytes},
        {"scratch_bytes", r.stats.scratch_bytes},
        {"bytes_per_occupied_voxel",
         static_cast<double>(r.stats.memory_bytes) / static_cast<double>(r.stats.occupied_voxels)},
    });
  }
  j["sonomap"] = modes;
  j["machine"] = cpuModelName();
  std::printf("%s\n", j.dump().c_str());
}

}  // namespace

void registerMappingBench(CLI::App& bench) {
  auto args = std::make_shared<BenchMappingArgs>();
  CLI::App* cmd =
      bench.add_subcommand("mapping", "This map vs OctoMap insertPointCloud on the same clouds");
  cmd->add_option("dataset", args->dataset, "Dataset folder")->required();
  cmd->add_option("--resolution", args->resolution_m, "Voxel size in metres")
      ->capture_default_str();
  cmd->add_option("--frames", args->frames, "Frames A:B")->capture_default_str();
  cmd->add_option("--stride", args->stride_px, "Keep every K-th pixel")->capture_default_str();
  cmd->add_option("--threads", args->threads, "sonomap ray-casting threads")->capture_default_str();
  cmd->add_option("--min-depth", args->min_depth_m, "Drop depth below (m)")->capture_default_str();
  cmd->add_option("--max-depth", args->max_depth_m, "Drop depth above (m)")->capture_default_str();
  cmd->add_option("--max-range", args->max_range_m, "Max ray range (m; <= 0 off)")
      ->capture_default_str();
  cmd->add_option("--rays-per-voxel", args->rays_per_voxel,
                  "Free-space rays per endpoint voxel, one sonomap run each (comma-separated): 0 "
                  "= every point's ray (OctoMap exact), 1 = one per voxel (OctoMap discretize), "
                  "8 = one per octant (the default of `sonomap map`)")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_flag("--geometry-only", args->geometry_only,
                "Drop the colors, so sonomap does what OctoMap's OcTree does (occupancy only)");
  cmd->add_flag("--skip-discretize", args->skip_discretize,
                "Do not time OctoMap with discretize on");
  cmd->callback([args] { runBenchMapping(*args); });
}

}  // namespace sonomap::app
