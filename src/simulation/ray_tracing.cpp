#include "sonomap/simulation/ray_tracing.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

#include <Eigen/Geometry>

namespace sonomap::simulation {
namespace {

std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// xoshiro256** (Blackman & Vigna): fast, and the same sequence on every platform.
class Random {
 public:
  explicit Random(std::uint64_t seed) {
    for (auto& s : s_) s = splitmix64(seed);
  }
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  std::uint64_t s_[4];
};

Eigen::Vector3d uniformDirection(Random& rng) {
  const double z = 2.0 * rng.uniform() - 1.0;
  const double phi = 2.0 * M_PI * rng.uniform();
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  return {r * std::cos(phi), r * std::sin(phi), z};
}

/// Lambert (cosine-weighted) direction about the unit normal n.
Eigen::Vector3d lambertDirection(const Eigen::Vector3d& n, Random& rng) {
  const Eigen::Vector3d helper =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d u = n.cross(helper).normalized();
  const Eigen::Vector3d v = n.cross(u);
  const double r2 = rng.uniform();
  const double r = std::sqrt(r2);
  const double phi = 2.0 * M_PI * rng.uniform();
  return (r * std::cos(phi) * u + r * std::sin(phi) * v + std::sqrt(1.0 - r2) * n).normalized();
}

struct ChunkResult {
  std::vector<EnergyHistogram> receivers;
  std::size_t reflections = 0, escaped_rays = 0, free_paths = 0;
  double free_path_m = 0.0;
  BandValues escaped_energy{};
};

struct Tracer {
  const AcousticScene& scene;
  const Eigen::Vector3d& source;
  std::size_t source_cell;
  const std::vector<Eigen::Vector3d>& receivers;
  const RayTracingOptions& options;
  double receiver_volume_m3;
  double max_path_m;

  /// Records the segment origin + t dir, t in [0, length], at every receiver it crosses.
  void record(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir, double length,
              double path_m, const BandValues& energy, ChunkResult& out) const {
    const double r2 = options.receiver_radius_m * options.receiver_radius_m;
    for (std::size_t i = 0; i < receivers.size(); ++i) {
      const Eigen::Vector3d oc = origin - receivers[i];
      const double b = dir.dot(oc);
      const double disc = b * b - (oc.squaredNorm() - r2);
      if (disc <= 0) continue;
      const double sq = std::sqrt(disc);
      const double t0 = std::max(0.0, -b - sq), t1 = std::min(length, -b + sq);
      if (t1 <= t0) continue;
      const double distance = path_m + 0.5 * (t0 + t1);
      const double weight = (t1 - t0) / receiver_volume_m3;
      BandValues e;
      for (int k = 0; k < kNumAnalysisBands; ++k)
        e[k] = energy[k] * weight * std::exp(-options.air_attenuation_per_m[k] * distance);
      out.receivers[i].add(distance / options.speed_of_sound_m_s, e);
    }
  }

  void traceOne(Random& rng, double ray_energy, ChunkResult& out) const {
    Eigen::Vector3d origin = source;
    Eigen::Vector3d dir = uniformDirection(rng);
    std::size_t cell = source_cell;
    BandValues energy;
    energy.fill(ray_energy);
    double path_m = 0.0;            // path length so far, with the ways into the surfaces
    double last_reflection_m = -1;  // path at the previous reflection (free paths)
    bool specular_only = true;
    for (int order = 0; order <= options.max_reflections; ++order) {
      const GridHit hit = scene.trace(origin, dir, cell, max_path_m - path_m);
      if (!(specular_only && order <= options.skip_specular_order))
        record(origin, dir, hit.distance_m, path_m, energy, out);
      if (!hit.hit) {
        if (hit.escaped) {
          ++out.escaped_rays;
          for (int k = 0; k < kNumAnalysisBands; ++k) out.escaped_energy[k] += energy[k];
        }
        return;
      }
      const Eigen::Vector3d point = origin + hit.distance_m * dir;
      const Eigen::Vector3d n = scene.reflectionNormal(hit.cell, hit.axis, hit.step);
      const SceneMaterial& m = scene.materials()[scene.materialOf(hit.cell)];
      double largest = 0.0;
      for (int k = 0; k < kNumAnalysisBands; ++k) {
        energy[k] *= 1.0 - m.absorption[k];
        largest = std::max(largest, energy[k]);
      }
      ++out.reflections;
      const double cos_in = std::abs(dir[hit.axis]);
      Eigen::Vector3d out_dir;
      if (rng.uniform() < m.scattering) {
        out_dir = lambertDirection(n, rng);
        specular_only = false;
      } else {
        out_dir = dir - 2.0 * dir.dot(n) * n;
      }
      // The face's own normal decides which side is air: a bent normal must not send the ray
      // into the wall.
      if (out_dir[hit.axis] * hit.step >= 0) out_dir[hit.axis] = -out_dir[hit.axis];
      out_dir.normalize();
      // The surface lies behind the face (acoustic_scene.hpp): the way there and back, at the
      // incoming and outgoing angles (2 d cos of a plane d further away).
      const double depth_m = scene.surfaceDepth_m(hit.cell, hit.axis, hit.step);
      path_m += hit.distance_m + depth_m * cos_in;
      if (last_reflection_m >= 0) {
        out.free_path_m += path_m - last_reflection_m;
        ++out.free_paths;
      }
      last_reflection_m = path_m;
      path_m += depth_m * std::abs(out_dir[hit.axis]);
      if (path_m >= max_path_m || largest <= 1e-15 * ray_energy) return;
      // Start just on the air side of the face, in the cell the ray came from.
      origin = point;
      origin[hit.axis] -= hit.step * 1e-9 * scene.resolution_m();
      cell = hit.before;
      dir = out_dir;
    }
  }
};

}  // namespace

void EnergyHistogram::add(double t_s, const BandValues& e) {
  if (!(t_s >= 0)) return;
  const auto bin = static_cast<std::size_t>(t_s / bin_s);
  if (bin >= bins) return;
  for (int k = 0; k < kNumAnalysisBands; ++k) at(bin, k) += e[k];
}

Expected<RayTracingResult> traceRays(const AcousticScene& scene, const Eigen::Vector3d& source_W,
                                     const std::vector<Eigen::Vector3d>& receivers_W,
                                     const RayTracingOptions& options) {
  if (options.rays == 0) return makeError("the number of rays must be positive");
  if (!(options.duration_s > 0 && options.duration_s <= 60))
    return makeError("duration {} s must be in (0, 60]", options.duration_s);
  if (!(options.bin_s > 0 && options.bin_s <= 0.1))
    return makeError("histogram bin {} s must be in (0, 0.1]", options.bin_s);
  if (!(options.receiver_radius_m > 0 && std::isfinite(options.receiver_radius_m)))
    return makeError("receiver radius {} m must be positive", options.receiver_radius_m);
  std::size_t source_cell = 0;
  if (!scene.cellOfPoint(source_W, source_cell))
    return makeError("source ({}, {}, {}) is outside the map", source_W.x(), source_W.y(),
                     source_W.z());
  if (scene.grid().occupied(source_cell))
    return makeError("source ({}, {}, {}) is inside an occupied voxel", source_W.x(), source_W.y(),
                     source_W.z());

  const auto start = std::chrono::steady_clock::now();
  const double r = options.receiver_radius_m;
  const Tracer tracer{scene,
                      source_W,
                      source_cell,
                      receivers_W,
                      options,
                      4.0 / 3.0 * M_PI * r * r * r,
                      options.duration_s * options.speed_of_sound_m_s};
  const std::size_t chunk = std::max<std::size_t>(1, options.rays_per_chunk);
  const std::size_t chunks = (options.rays + chunk - 1) / chunk;
  const auto bins = static_cast<std::size_t>(std::ceil(options.duration_s / options.bin_s));
  std::vector<ChunkResult> results(chunks);
  std::atomic<std::size_t> next{0};
  const double ray_energy = 1.0 / static_cast<double>(options.rays);
  const auto work = [&] {
    for (std::size_t c = next++; c < chunks; c = next++) {
      ChunkResult& out = results[c];
      out.receivers.resize(receivers_W.size());
      for (auto& h : out.receivers) h.resize(bins, options.bin_s);
      std::uint64_t s = options.seed;
      Random rng(splitmix64(s) ^ (0xA0761D6478BD642Full * (c + 1)));
      const std::size_t n = std::min(chunk, options.rays - c * chunk);
      for (std::size_t i = 0; i < n; ++i) tracer.traceOne(rng, ray_energy, out);
    }
  };
  const int threads = options.threads > 0
                          ? options.threads
                          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min<int>(threads, static_cast<int>(chunks)); ++t)
    pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();

  // Reduce in chunk order: the same sums whatever the thread count.
  RayTracingResult result;
  result.receivers.resize(receivers_W.size());
  for (auto& h : result.receivers) h.resize(bins, options.bin_s);
  std::size_t free_paths = 0;
  double free_path_m = 0.0;
  for (const ChunkResult& c : results) {
    for (std::size_t i = 0; i < receivers_W.size(); ++i)
      for (std::size_t j = 0; j < c.receivers[i].energy.size(); ++j)
        result.receivers[i].energy[j] += c.receivers[i].energy[j];
    result.stats.reflections += c.reflections;
    result.stats.escaped_rays += c.escaped_rays;
    for (int k = 0; k < kNumAnalysisBands; ++k)
      result.stats.escaped_energy[k] += c.escaped_energy[k];
    free_paths += c.free_paths;
    free_path_m += c.free_path_m;
  }
  result.stats.rays = options.rays;
  result.stats.mean_free_path_m = free_paths ? free_path_m / static_cast<double>(free_paths) : 0;
  result.stats.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace sonomap::simulation
