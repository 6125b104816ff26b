// `sonomap bench mapping`: this map against OctoMap's insertPointCloud on the same clouds, in one
// process: median/min/max ms per frame (wall clock, and process CPU time, which a loaded machine
// distorts less), occupied-voxel IoU, memory per occupied voxel, the load average around the run.

#include <algorithm>
#include <chrono>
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
  int rays_per_voxel = 0;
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

void runBenchMapping(const BenchMappingArgs& args) {
  map::MapOptions map_options;
  map_options.resolution_m = args.resolution_m;
  orFail(map_options.validate());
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

  map::IntegrationOptions integration;
  integration.threads = args.threads;
  integration.max_range_m = args.max_range_m;
  integration.ray_subsampling = args.rays_per_voxel > 0 ? map::RaySubsampling::kPerEndpointOctant
                                                        : map::RaySubsampling::kNone;
  const std::string load_before = loadAverage();
  map::VoxelMap ours(map_options);
  std::vector<double> ours_ms, ours_cpu_ms;
  for (const auto& s : scans) {
    ours_ms.push_back(
        timeMs([&] { ours.integrateScan(s.origin_W, s.cloud_W, integration); }, ours_cpu_ms));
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
  if (!args.skip_discretize) {
    auto tree_disc = exporting::makeOcTree(map_options);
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

  // Agreement of occupied voxels with OctoMap (discretize off: the same semantics).
  const auto theirs = exporting::octomapOccupiedKeys(*tree);
  std::size_t both = 0;
  for (const auto& k : theirs) both += ours.occupancyAt(k) == map::Occupancy::kOccupied ? 1 : 0;
  const map::MapStats stats = ours.stats();
  const double iou =
      static_cast<double>(both) / static_cast<double>(stats.occupied_voxels + theirs.size() - both);

  // Memory: ours as measured (color and histogram layers included); OctoMap's ColorOcTree with
  // the same tree structure (its memoryUsage() formula with ColorOcTreeNode), a lower bound since
  // color differences can only prevent pruning.
  const std::size_t octo_nodes = tree->size();
  const std::size_t octo_leaves = tree->getNumLeafNodes();
  const std::size_t color_tree_bytes = sizeof(octomap::ColorOcTree) +
                                       octo_nodes * sizeof(octomap::ColorOcTreeNode) +
                                       (octo_nodes - octo_leaves) * 8 * sizeof(void*);
  const double ours_bpv =
      static_cast<double>(stats.memory_bytes) / static_cast<double>(stats.occupied_voxels);
  const double octo_bpv =
      static_cast<double>(color_tree_bytes) / static_cast<double>(theirs.size());

  const Timing t_ours = summarize(ours_ms), t_octo = summarize(octo_ms);
  const Timing c_ours = summarize(ours_cpu_ms), c_octo = summarize(octo_cpu_ms);
  std::printf("machine: %s, %u hardware threads\n", cpuModelName().c_str(),
              std::thread::hardware_concurrency());
  std::printf("%-28s %10s %10s %10s\n", "ms per frame", "median", "min", "max");
  std::printf("%-28s %10.2f %10.2f %10.2f\n", "sonomap", t_ours.median_ms, t_ours.min_ms,
              t_ours.max_ms);
  std::printf("%-28s %10.2f %10.2f %10.2f\n", "octomap (discretize off)", t_octo.median_ms,
              t_octo.min_ms, t_octo.max_ms);
  Timing t_disc;
  if (!octo_disc_ms.empty()) {
    t_disc = summarize(octo_disc_ms);
    std::printf("%-28s %10.2f %10.2f %10.2f\n", "octomap (discretize on)", t_disc.median_ms,
                t_disc.min_ms, t_disc.max_ms);
  }
  std::printf("speedup (median, vs discretize off): %.1fx; vs discretize on: %.1fx\n",
              t_octo.median_ms / t_ours.median_ms,
              octo_disc_ms.empty() ? 0.0 : t_disc.median_ms / t_ours.median_ms);
  std::printf("process CPU ms per frame (median): sonomap %.2f, octomap %.2f, speedup %.1fx\n",
              c_ours.median_ms, c_octo.median_ms, c_octo.median_ms / c_ours.median_ms);
  std::printf("load average: before %s, after %s\n", load_before.c_str(), load_after.c_str());
  std::printf("occupied voxels: sonomap %zu, octomap %zu, IoU %.5f\n", stats.occupied_voxels,
              theirs.size(), iou);
  std::printf(
      "bytes per occupied voxel: sonomap %.1f (color + histogram included), octomap ColorOcTree "
      "%.1f\n",
      ours_bpv, octo_bpv);

  nlohmann::json j;
  j["benchmark"] = "mapping";
  j["dataset"] = args.dataset;
  j["frames"] = n;
  j["points_per_frame"] = static_cast<double>(total_points) / static_cast<double>(n);
  j["resolution_m"] = args.resolution_m;
  j["threads"] = args.threads;
  j["rays_per_endpoint_voxel"] = args.rays_per_voxel;
  j["ours_ms_per_frame"] = t_ours.median_ms;
  j["ours_ms_min"] = t_ours.min_ms;
  j["ours_ms_max"] = t_ours.max_ms;
  j["octomap_ms_per_frame"] = t_octo.median_ms;
  j["octomap_ms_min"] = t_octo.min_ms;
  j["octomap_ms_max"] = t_octo.max_ms;
  j["octomap_discretize_ms_per_frame"] =
      octo_disc_ms.empty() ? nullptr : nlohmann::json(t_disc.median_ms);
  j["speedup"] = t_octo.median_ms / t_ours.median_ms;
  j["ours_cpu_ms_per_frame"] = c_ours.median_ms;
  j["octomap_cpu_ms_per_frame"] = c_octo.median_ms;
  j["speedup_cpu"] = c_octo.median_ms / c_ours.median_ms;
  j["load_average_before"] = load_before;
  j["load_average_after"] = load_after;
  j["occupied_iou"] = iou;
  j["ours_occupied_voxels"] = stats.occupied_voxels;
  j["octomap_occupied_voxels"] = theirs.size();
  j["ours_bytes_per_occupied_voxel"] = ours_bpv;
  j["octomap_bytes_per_occupied_voxel"] = octo_bpv;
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
  cmd->add_option(
         "--rays-per-voxel", args->rays_per_voxel,
         "Free-space rays per endpoint voxel (0 = every point's ray, OctoMap's exact semantics)")
      ->capture_default_str();
  cmd->add_flag("--skip-discretize", args->skip_discretize,
                "Do not time OctoMap with discretize on");
  cmd->callback([args] { runBenchMapping(*args); });
}

}  // namespace sonomap::app
