// The `sonomap` Python module (pybind11): maps, mapping from numpy frames, queries, datasets,
// room acoustics and the acoustic simulation, over the library's public API. docs/python.md.

#include <dlfcn.h>
#include <sys/mman.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "sonomap/acoustics/air_absorption.hpp"
#include "sonomap/acoustics/material_database.hpp"
#include "sonomap/acoustics/room_acoustics.hpp"
#include "sonomap/core/data_dir.hpp"
#include "sonomap/core/error.hpp"
#include "sonomap/core/frame.hpp"
#include "sonomap/core/transform.hpp"
#include "sonomap/io/frame_source.hpp"
#include "sonomap/io/rgbd_to_cloud.hpp"
#include "sonomap/map/map_file.hpp"
#include "sonomap/map/ray_traversal.hpp"
#include "sonomap/map/voxel_map.hpp"
#include "sonomap/perception/category_segmentation.hpp"
#include "sonomap/perception/crf_refinement.hpp"
#include "sonomap/perception/label_mapping.hpp"
#include "sonomap/perception/model_manifest.hpp"
#include "sonomap/perception/segmenter.hpp"
#include "sonomap/pipeline/geometry_mapping.hpp"
#include "sonomap/pipeline/map_config.hpp"
#include "sonomap/pipeline/mapping_session.hpp"
#include "sonomap/pipeline/perception_labeling.hpp"
#include "sonomap/simulation/acoustic_scene.hpp"
#include "sonomap/simulation/reflection_path.hpp"
#include "sonomap/simulation/simulation.hpp"

namespace py = pybind11;
using namespace py::literals;

namespace sonomap::python {
namespace {

/// A library Error on its way to Python (registered as sonomap.Error, a RuntimeError).
struct LibraryError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

template <typename T>
T unwrap(Expected<T>&& e) {
  if (!e) throw LibraryError(e.error().message);
  return std::move(e).value();
}
void check(const Status& s) {
  if (!s) throw LibraryError(s.error().message);
}

[[noreturn]] void valueError(const std::string& message) { throw py::value_error(message); }

// ---------------------------------------------------------------------------------------------
// numpy argument checks: dtype, shape and contiguity are checked, never converted silently.

template <typename T>
const char* dtypeName() {
  if constexpr (std::is_same_v<T, float>) return "float32";
  if constexpr (std::is_same_v<T, double>) return "float64";
  if constexpr (std::is_same_v<T, std::uint8_t>) return "uint8";
  return "?";
}

/// `obj` as a C-contiguous array of T with the given shape (-1: any extent).
template <typename T>
py::array_t<T> checkedArray(const py::handle& obj, const char* name,
                            std::vector<py::ssize_t> shape) {
  if (!py::isinstance<py::array>(obj)) {
    throw py::type_error(
        fmt::format("{}: expected a numpy array, got {}", name,
                    py::str(py::type::handle_of(obj).attr("__name__")).cast<std::string>()));
  }
  const auto a = py::reinterpret_borrow<py::array>(obj);
  if (!a.dtype().is(py::dtype::of<T>())) {
    throw py::type_error(fmt::format("{}: expected dtype {}, got {}", name, dtypeName<T>(),
                                     py::str(a.dtype()).cast<std::string>()));
  }
  bool shape_ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
  for (std::size_t i = 0; shape_ok && i < shape.size(); ++i) {
    shape_ok = shape[i] < 0 || a.shape(static_cast<py::ssize_t>(i)) == shape[i];
  }
  if (!shape_ok) {
    std::string want = "(", got = "(";
    for (std::size_t i = 0; i < shape.size(); ++i) {
      want += (i ? ", " : "") + (shape[i] < 0 ? std::string("N") : std::to_string(shape[i]));
    }
    for (py::ssize_t i = 0; i < a.ndim(); ++i) got += (i ? ", " : "") + std::to_string(a.shape(i));
    throw py::value_error(fmt::format("{}: expected shape {}), got {})", name, want, got));
  }
  if (!(a.flags() & py::array::c_style)) {
    throw py::value_error(
        fmt::format("{}: the array is not C-contiguous (pass numpy.ascontiguousarray(...))", name));
  }
  return py::reinterpret_borrow<py::array_t<T>>(a);
}

/// A (3,) or (N,3) point argument of any float dtype, as float64 copies.
std::vector<Eigen::Vector3d> pointsArg(const py::handle& obj, const char* name) {
  py::array_t<double, py::array::c_style | py::array::forcecast> a;
  try {
    a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!a) throw py::type_error(fmt::format("{}: expected an (N, 3) array of floats", name));
  if (!(a.ndim() == 2 && a.shape(1) == 3) && !(a.ndim() == 1 && a.shape(0) == 3)) {
    throw py::value_error(fmt::format("{}: expected shape (N, 3) or (3,)", name));
  }
  const py::ssize_t n = a.ndim() == 1 ? 1 : a.shape(0);
  std::vector<Eigen::Vector3d> out(static_cast<std::size_t>(n));
  const double* d = a.data();
  for (py::ssize_t i = 0; i < n; ++i)
    out[static_cast<std::size_t>(i)] = {d[3 * i], d[3 * i + 1], d[3 * i + 2]};
  return out;
}

Eigen::Vector3d vector3Arg(const py::handle& obj, const char* name) {
  const auto v = pointsArg(obj, name);
  if (v.size() != 1) throw py::value_error(fmt::format("{}: expected 3 numbers", name));
  if (!v[0].allFinite()) throw py::value_error(fmt::format("{}: has NaN or infinite values", name));
  return v[0];
}

template <typename T>
py::array_t<T> newArray(std::vector<py::ssize_t> shape) {
  return py::array_t<T>(shape);
}

/// Runs body(first, last) over [0, n) split into contiguous parts, one per hardware thread (one
/// part if n < 2 * min_per_part). The threads touch no Python object.
template <typename F>
void parallelRanges(std::size_t n, F&& body, std::size_t min_per_part = 512) {
  const std::size_t threads =
      n < 2 * min_per_part ? 1 : std::clamp<std::size_t>(std::thread::hardware_concurrency(), 1, 8);
  std::vector<std::thread> workers;
  for (std::size_t t = 1; t < threads; ++t) {
    workers.emplace_back([&, t] { body(n * t / threads, n * (t + 1) / threads); });
  }
  body(0, n / threads);
  for (auto& w : workers) w.join();
}

/// The most recently released result area, kept for the next result of about its size: its
/// pages are already faulted in, so refilling them skips the kernel's zeroing of fresh pages
/// (about a third of a 1 M-voxel voxels() call). One area of at most kSpareMaxBytes is kept; a
/// mutex guards it (capsule destructors and voxels() both run with the GIL, but need not).
struct SpareArea {
  static constexpr std::size_t kSpareMaxBytes = std::size_t{512} << 20;
  std::mutex mutex;
  void* p = nullptr;
  std::size_t bytes = 0;

  static SpareArea& instance() {
    static SpareArea* spare = new SpareArea();  // never destroyed: capsules may outlive statics
    return *spare;
  }
  /// The kept area if it holds `bytes` without wasting more than a quarter; else nullptr.
  std::pair<void*, std::size_t> take(std::size_t wanted) {
    std::lock_guard lock(mutex);
    if (p == nullptr || bytes < wanted || bytes - wanted > bytes / 4) return {nullptr, 0};
    return {std::exchange(p, nullptr), std::exchange(bytes, 0)};
  }
  /// Keeps a released area (unmapping the one kept before), or unmaps it if too large.
  void give(void* area, std::size_t size) {
    std::pair<void*, std::size_t> drop{area, size};
    if (size <= kSpareMaxBytes) {
      std::lock_guard lock(mutex);
      drop = {std::exchange(p, area), std::exchange(bytes, size)};
    }
    if (drop.first != nullptr) ::munmap(drop.first, drop.second);
  }
};

/// One memory area shared by the arrays of a large result (the capsule releases it once the last
/// array is gone), mapped up front in huge pages where the kernel offers them: a 1 M-voxel
/// voxels() result is 66 MB, and faulting it in page by page from two filling threads took about
/// twice as long as mapping it populated (measured on a 2-core VM). A released area is reused by
/// the next result that fits it (SpareArea); every array element is written before it is seen.
class ArrayArena {
 public:
  explicit ArrayArena(std::size_t bytes) : bytes_(std::max<std::size_t>(bytes, 1)) {
    auto [p, size] = SpareArea::instance().take(bytes_);
    if (p == nullptr) {
      size = bytes_;
      p = ::mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
      if (p == MAP_FAILED) throw std::bad_alloc();
      // Hints: kernels without transparent huge pages (or before Linux 5.14) ignore them, and
      // the pages are then faulted in as the arrays are filled. The kernel zeroes the pages it
      // populates: each thread populates its share of the 2 MB huge pages (2-3 ms less on the
      // first call of a 1 M-voxel result, 2 cores).
      ::madvise(p, size, MADV_HUGEPAGE);
      constexpr std::size_t kHugePage = std::size_t{2} << 20;
      parallelRanges((size + kHugePage - 1) / kHugePage,
                     [&](std::size_t first, std::size_t last) {
                       const std::size_t begin = first * kHugePage;
                       const std::size_t end = std::min(size, last * kHugePage);
                       if (begin < end) {
                         ::madvise(static_cast<std::byte*>(p) + begin, end - begin,
                                   MADV_POPULATE_WRITE);
                       }
                     },
                     /*min_per_part=*/4);
    }
    base_ = static_cast<std::byte*>(p);
    bytes_ = size;
    owner_ = py::capsule(new std::pair<void*, std::size_t>(p, size), [](void* q) {
      auto* area = static_cast<std::pair<void*, std::size_t>*>(q);
      SpareArea::instance().give(area->first, area->second);
      delete area;
    });
  }
  /// The next array of `shape`, 64-byte aligned inside the area.
  template <typename T>
  py::array_t<T> take(std::vector<py::ssize_t> shape) {
    std::size_t count = 1;
    for (const auto d : shape) count *= static_cast<std::size_t>(d);
    used_ = (used_ + 63) / 64 * 64;
    T* p = reinterpret_cast<T*>(base_ + used_);
    used_ += count * sizeof(T);
    if (used_ > bytes_) throw std::logic_error("ArrayArena: sized too small");
    return py::array_t<T>(shape, p, owner_);
  }
  /// Bytes for arrays of these element counts and sizes, with the alignment padding.
  static std::size_t bytesFor(std::initializer_list<std::size_t> array_bytes) {
    std::size_t total = 0;
    for (const std::size_t b : array_bytes) total += (b + 63) / 64 * 64;
    return total;
  }

 private:
  std::size_t bytes_;
  std::byte* base_ = nullptr;
  std::size_t used_ = 0;
  py::capsule owner_;
};

// ---------------------------------------------------------------------------------------------
// Map

using MapPtr = std::shared_ptr<map::VoxelMap>;

py::dict boundsDict(const map::VoxelMap& m) {
  const auto b = m.occupiedBounds();
  if (!b) return {};
  py::dict d;
  d["min_m"] = py::make_tuple(b->min_m.x(), b->min_m.y(), b->min_m.z());
  d["max_m"] = py::make_tuple(b->max_m.x(), b->max_m.y(), b->max_m.z());
  d["min_key"] = py::make_tuple(b->min_key.x, b->min_key.y, b->min_key.z);
  d["max_key"] = py::make_tuple(b->max_key.x, b->max_key.y, b->max_key.z);
  return d;
}

/// The occupied voxels as numpy arrays (copies), ordered by block key, then x-fastest inside a
/// block: deterministic for equal maps.
/// The GIL is held throughout (as in every call that reads or writes a map): Mapper.add_frame
/// mutates its map, so a released GIL would let another thread read it mid-update.
py::dict voxelArrays(const map::VoxelMap& m) {
  std::vector<std::pair<map::VoxelKey, const map::VoxelBlock*>> blocks;
  m.forEachBlock(
      [&](const map::VoxelKey& k, const map::VoxelBlock& b) { blocks.emplace_back(k, &b); });
  std::sort(blocks.begin(), blocks.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  const float threshold = m.model().threshold;
  // Pass 1 counts each block's occupied voxels over its packed log-odds (contiguous floats, a
  // compare each), so pass 2 knows where each block's rows go and fills blocks in parallel.
  std::vector<std::size_t> first_row(blocks.size() + 1, 0);
  parallelRanges(blocks.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t bi = begin; bi < end; ++bi) {
      std::size_t count = 0;
      for (const float v : blocks[bi].second->log_odds) count += v >= threshold ? 1 : 0;
      first_row[bi + 1] = count;
    }
  });
  for (std::size_t bi = 0; bi < blocks.size(); ++bi) first_row[bi + 1] += first_row[bi];
  const std::size_t n = first_row.back();
  constexpr int kBins = map::MaterialHistogram::kBins;
  const auto sn = static_cast<py::ssize_t>(n);
  ArrayArena arena(
      ArrayArena::bytesFor({n * 3 * sizeof(double), n * 3 * sizeof(std::int32_t), n * sizeof(float),
                            n * 3, n, n * sizeof(float), n * kBins * sizeof(std::uint16_t)}));
  auto centers = arena.take<double>({sn, 3});
  auto keys = arena.take<std::int32_t>({sn, 3});
  auto log_odds = arena.take<float>({sn});
  auto colors = arena.take<std::uint8_t>({sn, 3});
  auto material = arena.take<std::uint8_t>({sn});
  auto confidence = arena.take<float>({sn});
  auto histograms = arena.take<std::uint16_t>({sn, kBins});
  double* c = centers.mutable_data();
  std::int32_t* k = keys.mutable_data();
  float* lo = log_odds.mutable_data();
  std::uint8_t* rgb = colors.mutable_data();
  std::uint8_t* mat = material.mutable_data();
  float* conf = confidence.mutable_data();
  std::uint16_t* hist = histograms.mutable_data();
  const double res = m.resolution_m();
  // Pass 2 walks each block's observed mask and its log-odds in step (the i-th set bit is the
  // i-th value), and its attribute mask beside it, so no voxel needs a rank or select search.
  parallelRanges(blocks.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t bi = begin; bi < end; ++bi) {
      std::size_t j = first_row[bi];
      if (j == first_row[bi + 1]) continue;
      const map::VoxelKey& bk = blocks[bi].first;
      const map::VoxelBlock& block = *blocks[bi].second;
      std::size_t r = 0;
      std::size_t attributes_before = 0;  // attribute entries in the words before w
      for (int w = 0; w < map::kBlockWords; ++w) {
        std::uint64_t bits = block.observed.words[w];
        const std::uint64_t with_attributes = block.has_attributes.words[w];
        // Most words hold free voxels only: a branch-free compare over their values skips them.
        const auto count = static_cast<std::size_t>(std::popcount(bits));
        bool any = false;
        for (std::size_t t = 0; t < count; ++t) any |= block.log_odds[r + t] >= threshold;
        if (!any) {
          r += count;
          bits = 0;
        }
        while (bits != 0) {
          const int bit = std::countr_zero(bits);
          bits &= bits - 1;
          const float l = block.log_odds[r++];
          if (l < threshold) continue;
          const int i = w * 64 + bit;
          const map::VoxelKey key{
              bk.x * map::kBlockSize + (i & (map::kBlockSize - 1)),
              bk.y * map::kBlockSize + ((i >> map::kBlockBits) & (map::kBlockSize - 1)),
              bk.z * map::kBlockSize + (i >> (2 * map::kBlockBits))};
          k[3 * j] = key.x;
          k[3 * j + 1] = key.y;
          k[3 * j + 2] = key.z;
          c[3 * j] = (key.x + 0.5) * res;
          c[3 * j + 1] = (key.y + 0.5) * res;
          c[3 * j + 2] = (key.z + 0.5) * res;
          lo[j] = l;
          const bool has = ((with_attributes >> bit) & 1u) != 0;
          const map::VoxelAttributes* a =
              has ? &block.attributes[attributes_before +
                                      static_cast<std::size_t>(std::popcount(
                                          with_attributes & ((std::uint64_t{1} << bit) - 1)))]
                  : nullptr;
          const Rgb8 color = a ? a->color() : Rgb8{};
          rgb[3 * j] = color.r;
          rgb[3 * j + 1] = color.g;
          rgb[3 * j + 2] = color.b;
          mat[j] = a ? a->histogram.material() : kUnknownLabel;
          conf[j] = a ? a->histogram.confidence() : 0.0f;
          for (int h = 0; h < kBins; ++h) {
            hist[kBins * j + static_cast<std::size_t>(h)] = a ? a->histogram.count(h) : 0;
          }
          ++j;
        }
        attributes_before += static_cast<std::size_t>(std::popcount(with_attributes));
      }
    }
  });
  py::dict d;
  d["centers"] = centers;
  d["keys"] = keys;
  d["log_odds"] = log_odds;
  d["colors"] = colors;
  d["material"] = material;
  d["confidence"] = confidence;
  d["histograms"] = histograms;
  return d;
}

py::array_t<float> occupancyAt(const map::VoxelMap& m, const py::handle& points) {
  const auto p = pointsArg(points, "points");
  auto out = newArray<float>({static_cast<py::ssize_t>(p.size())});
  float* o = out.mutable_data();
  const auto& model = m.model();
  for (std::size_t i = 0; i < p.size(); ++i) {
    o[i] = std::numeric_limits<float>::quiet_NaN();
    if (!p[i].allFinite()) continue;
    if (const auto v = m.voxel(m.keyOf(p[i]))) {
      o[i] = static_cast<float>(1.0 - 1.0 / (1.0 + std::exp(static_cast<double>(v->log_odds))));
    }
    (void)model;
  }
  return out;
}

py::array_t<std::uint8_t> materialAt(const map::VoxelMap& m, const py::handle& points) {
  const auto p = pointsArg(points, "points");
  auto out = newArray<std::uint8_t>({static_cast<py::ssize_t>(p.size())});
  std::uint8_t* o = out.mutable_data();
  for (std::size_t i = 0; i < p.size(); ++i) {
    o[i] = kUnknownLabel;
    if (!p[i].allFinite()) continue;
    if (const auto v = m.voxel(m.keyOf(p[i]))) o[i] = v->material();
  }
  return out;
}

py::object castRay(const map::VoxelMap& m, const py::handle& origin_obj,
                   const py::handle& direction_obj, double max_range_m) {
  const Eigen::Vector3d origin = vector3Arg(origin_obj, "origin");
  const Eigen::Vector3d direction = vector3Arg(direction_obj, "direction");
  if (!(direction.norm() > 0)) valueError("direction: must not be zero");
  if (!(std::isfinite(max_range_m) && max_range_m > 0))
    valueError("max_range: must be finite and > 0");
  const Eigen::Vector3d end = origin + direction.normalized() * max_range_m;
  std::optional<map::VoxelKey> hit;
  const auto visit = [&](const map::VoxelKey& k) {
    if (!hit && m.occupancyAt(k) == map::Occupancy::kOccupied) hit = k;
  };
  map::traverseRay(origin.cast<float>(), end.cast<float>(), m.resolution_m(),
                   1.0 / m.resolution_m(), visit);
  if (!hit) visit(m.keyOf(end));  // traverseRay leaves out the end voxel
  if (!hit) return py::none();
  const Eigen::Vector3d c = m.centerOf(*hit);
  auto out = newArray<double>({3});
  std::memcpy(out.mutable_data(), c.data(), 3 * sizeof(double));
  return out;
}

// ---------------------------------------------------------------------------------------------
// Materials and acoustics

std::pair<acoustics::MaterialDatabase, acoustics::MaterialAssignment> loadMaterials(
    const std::optional<std::string>& materials, const std::optional<std::string>& assignment,
    const map::VoxelMap& m) {
  const std::filesystem::path db_path =
      materials ? std::filesystem::path(*materials) : acoustics::defaultMaterialsPath();
  const std::filesystem::path as_path =
      assignment ? std::filesystem::path(*assignment) : acoustics::defaultAssignmentPath();
  auto db = unwrap(acoustics::MaterialDatabase::load(db_path));
  auto as = unwrap(acoustics::MaterialAssignment::load(as_path, db));
  std::array<bool, kNumCategories> used{};
  m.forEachOccupied([&](const map::VoxelView& v) {
    if (v.material() < kNumCategories) used[v.material()] = true;
  });
  check(as.checkUsedCategories(db, used, as_path.string(), db_path.string(), "the map"));
  return {std::move(db), std::move(as)};
}

py::object jsonLoads(const std::string& text) {
  return py::module_::import("json").attr("loads")(text);
}

py::object roomAcoustics(const map::VoxelMap& m, double temperature_c, double humidity_percent,
                         double pressure_kpa, bool air_absorption, bool envelope,
                         bool complete_objects, const std::string& unknown_material,
                         const std::optional<std::string>& materials,
                         const std::optional<std::string>& assignment) {
  const auto [db, as] = loadMaterials(materials, assignment, m);
  acoustics::RoomAcousticsOptions o;
  o.reverberation.atmosphere = {temperature_c, humidity_percent, pressure_kpa};
  o.reverberation.air_absorption = air_absorption;
  o.unknown_material = unknown_material;
  o.envelope.enabled = envelope;
  o.envelope.complete_objects = complete_objects;
  check(o.reverberation.atmosphere.validate());
  std::string json;
  {
    auto report = acoustics::analyzeRoom(m, db, as, o);
    if (!report) {
      throw LibraryError(report.error().message);
    }
    json = acoustics::reportToJson(*report);
  }
  return jsonLoads(json);
}

/// The acoustic scene of `sonomap simulate` / `trace` on a map: its materials, the scattering
/// default and the envelope of an open scan.
Expected<simulation::AcousticScene> buildScene(const map::VoxelMap& m,
                                               const std::optional<std::string>& materials,
                                               const std::optional<std::string>& assignment,
                                               double scattering,
                                               const std::string& unknown_material, bool envelope,
                                               bool complete_objects) {
  const auto [db, as] = loadMaterials(materials, assignment, m);
  simulation::SceneOptions so;
  so.default_scattering = scattering;
  so.unknown_material = unknown_material;
  so.envelope.enabled = envelope;
  so.envelope.complete_objects = complete_objects;
  return simulation::AcousticScene::build(m, db, as, so);
}

py::object simulate(const MapPtr& m, const py::handle& sources_obj, const py::handle& receivers_obj,
                    std::size_t rays, int order, double duration_s, std::uint64_t seed, int threads,
                    double temperature_c, double humidity_percent, double pressure_kpa,
                    bool air_absorption, bool envelope, bool complete_objects, double scattering,
                    bool impulse_responses, const std::string& unknown_material,
                    const std::optional<std::string>& materials,
                    const std::optional<std::string>& assignment) {
  if (!m) throw py::type_error("map: expected a sonomap.Map");
  const auto sources = pointsArg(sources_obj, "sources");
  const auto receivers = pointsArg(receivers_obj, "receivers");
  for (const auto& p : sources)
    if (!p.allFinite()) valueError("sources: NaN or infinite position");
  for (const auto& p : receivers)
    if (!p.allFinite()) valueError("receivers: NaN or infinite position");
  if (rays == 0) valueError("rays: must be positive");
  if (!(scattering >= 0 && scattering <= 1)) valueError("scattering: must be in [0, 1]");
  simulation::SimulationOptions o;
  o.max_order = order;
  o.rays.rays = rays;
  o.rays.duration_s = duration_s;
  o.rays.seed = seed;
  o.rays.threads = threads;
  o.atmosphere = {temperature_c, humidity_percent, pressure_kpa};
  o.air_absorption = air_absorption;
  o.impulse_responses = impulse_responses;
  check(o.validate());
  std::string json;
  std::vector<std::vector<float>> irs;
  {
    auto scene = buildScene(*m, materials, assignment, scattering, unknown_material, envelope,
                            complete_objects);
    Expected<simulation::SimulationResult> result =
        scene ? simulation::simulate(*scene, sources, receivers, o)
              : Expected<simulation::SimulationResult>(scene.error());
    if (!result) {
      throw LibraryError(result.error().message);
    }
    json = simulation::simulationToJson(*result, *scene, o, false);
    for (auto& p : result->pairs) irs.push_back(std::move(p.impulse_response));
  }
  py::dict d = jsonLoads(json);
  py::list ir_list;
  for (const auto& ir : irs) {
    auto a = newArray<float>({static_cast<py::ssize_t>(ir.size())});
    if (!ir.empty()) std::memcpy(a.mutable_data(), ir.data(), ir.size() * sizeof(float));
    ir_list.append(a);
  }
  d["impulse_responses"] = ir_list;
  d["sample_rate_hz"] = o.sample_rate_hz;
  return d;
}

/// sonomap.trace: the segments of `sonomap trace --json`, on a map.
py::list traceReflections(const MapPtr& m, const py::handle& origin_obj,
                          const py::handle& direction_obj, int bounces, double max_distance_m,
                          bool air_absorption, double temperature_c, double humidity_percent,
                          double pressure_kpa, bool envelope, bool complete_objects,
                          double scattering, const std::string& unknown_material,
                          const std::optional<std::string>& materials,
                          const std::optional<std::string>& assignment) {
  if (!m) throw py::type_error("map: expected a sonomap.Map");
  const auto origin = pointsArg(origin_obj, "origin");
  if (origin.size() != 1 || !origin[0].allFinite())
    valueError("origin: expected one finite (3,) position");
  const auto d = py::array_t<double, py::array::forcecast>::ensure(direction_obj);
  if (!d || d.ndim() != 1 || (d.shape(0) != 2 && d.shape(0) != 3))
    valueError("direction: expected a (3,) vector or (azimuth_deg, elevation_deg)");
  Eigen::Vector3d direction;
  if (d.shape(0) == 2) {
    if (!std::isfinite(d.at(0)) || !(d.at(1) >= -90.0 && d.at(1) <= 90.0))
      valueError("direction: azimuth must be finite and elevation in [-90, 90] degrees");
    direction = simulation::directionFromAzimuthElevation(d.at(0), d.at(1));
  } else {
    direction = Eigen::Vector3d(d.at(0), d.at(1), d.at(2));
  }
  if (bounces < 0 || bounces > 1000) valueError("bounces: must be in [0, 1000]");
  if (!(scattering >= 0 && scattering <= 1)) valueError("scattering: must be in [0, 1]");
  simulation::ReflectionPathOptions o;
  o.max_bounces = bounces;
  o.max_distance_m = max_distance_m;
  if (air_absorption) {
    const acoustics::AtmosphereOptions atmosphere{temperature_c, humidity_percent, pressure_kpa};
    check(atmosphere.validate());
    o.air_attenuation_per_m = acoustics::airEnergyAttenuationBands_per_m(atmosphere);
  }
  auto scene = buildScene(*m, materials, assignment, scattering, unknown_material, envelope,
                          complete_objects);
  if (!scene) throw LibraryError(scene.error().message);
  auto path = simulation::traceReflectionPath(*scene, origin[0], direction, o);
  if (!path) throw LibraryError(path.error().message);
  const auto vec = [](const Eigen::Vector3d& v) {
    auto a = newArray<double>({3});
    std::copy(v.data(), v.data() + 3, a.mutable_data());
    return a;
  };
  py::list segments;
  for (const auto& seg : *path) {
    py::dict j("start"_a = vec(seg.start_W), "end"_a = vec(seg.end_W), "length_m"_a = seg.length_m,
               "distance_m"_a = seg.distance_m, "reflects"_a = seg.reflects,
               "escaped"_a = seg.escaped,
               "energy"_a = std::vector<double>(seg.energy.begin(), seg.energy.end()));
    if (seg.reflects) {
      j["material"] = scene->materials()[seg.material].name;
      j["plane"] = seg.plane;
      j["normal"] = vec(seg.normal);
    }
    segments.append(j);
  }
  return segments;
}

// ---------------------------------------------------------------------------------------------
// Frames and mapping

Eigen::Matrix3d intrinsicsMatrix(const PinholeIntrinsics& k) {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = k.fx_px;
  K(1, 1) = k.fy_px;
  K(0, 2) = k.cx_px;
  K(1, 2) = k.cy_px;
  return K;
}

py::dict frameToDict(const Frame& f) {
  py::dict d;
  d["index"] = f.index;
  d["timestamp_s"] = f.timestamp_s;
  const auto h = static_cast<py::ssize_t>(f.depth_m.height()),
             w = static_cast<py::ssize_t>(f.depth_m.width());
  auto depth = newArray<float>({h, w});
  if (!f.depth_m.empty())
    std::memcpy(depth.mutable_data(), f.depth_m.data(), f.depth_m.size() * sizeof(float));
  d["depth"] = depth;
  if (!f.color.empty()) {
    auto color = newArray<std::uint8_t>({f.color.height(), f.color.width(), 3});
    std::memcpy(color.mutable_data(), f.color.data(), f.color.size() * 3);
    d["color"] = color;
  } else {
    d["color"] = py::none();
  }
  if (!f.categories.empty()) {
    auto labels = newArray<std::uint8_t>({f.categories.height(), f.categories.width()});
    std::memcpy(labels.mutable_data(), f.categories.data(), f.categories.size());
    d["labels"] = labels;
  } else {
    d["labels"] = py::none();
  }
  auto K = newArray<double>({3, 3});
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> Kr = intrinsicsMatrix(f.intrinsics);
  std::memcpy(K.mutable_data(), Kr.data(), 9 * sizeof(double));
  d["K"] = K;
  auto T = newArray<double>({4, 4});
  const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> Tr = f.T_W_S.matrix();
  std::memcpy(T.mutable_data(), Tr.data(), 16 * sizeof(double));
  d["pose"] = T;
  d["source"] = f.source;
  return d;
}

struct Dataset {
  std::unique_ptr<io::FrameSource> source;
  [[nodiscard]] py::dict read(py::ssize_t position) const {
    const auto n = static_cast<py::ssize_t>(source->size());
    if (position < 0) position += n;
    if (position < 0 || position >= n)
      throw py::index_error(fmt::format("frame {} of {}", position, n));
    Expected<Frame> f = [&] {
      py::gil_scoped_release release;
      return source->read(static_cast<std::size_t>(position));
    }();
    return frameToDict(unwrap(std::move(f)));
  }
};

// ---------------------------------------------------------------------------------------------
// Segmentation and the dense CRF

Image<Rgb8> rgbImageArg(const py::handle& obj, const char* name) {
  const auto a = checkedArray<std::uint8_t>(obj, name, {-1, -1, 3});
  Image<Rgb8> image(static_cast<int>(a.shape(1)), static_cast<int>(a.shape(0)));
  std::memcpy(image.data(), a.data(), image.size() * 3);
  return image;
}

/// labels (H,W) uint8 (255 unknown), confidence (H,W) float32, probabilities (9,H,W) float32
/// (planes: the 8 categories, then unknown).
py::dict segmentationToDict(const perception::CategorySegmentation& s) {
  const py::ssize_t h = s.height_px, w = s.width_px;
  auto labels = newArray<std::uint8_t>({h, w});
  auto confidence = newArray<float>({h, w});
  auto probabilities = newArray<float>({perception::kNumCategoryPlanes, h, w});
  std::memcpy(labels.mutable_data(), s.labels.data(), s.labels.size());
  std::memcpy(confidence.mutable_data(), s.confidence.data(), s.confidence.size() * sizeof(float));
  std::memcpy(probabilities.mutable_data(), s.probabilities.data(),
              s.probabilities.size() * sizeof(float));
  return py::dict("labels"_a = labels, "confidence"_a = confidence,
                  "probabilities"_a = probabilities);
}

/// A loaded network. segment() releases the GIL; a mutex keeps one inference at a time per
/// network (cv::dnn::Net is not reentrant).
class PySegmenter {
 public:
  PySegmenter(const std::string& model, int threads, const std::vector<std::string>& models_dirs) {
    if (threads < 1) valueError("threads: must be >= 1");
    std::vector<std::filesystem::path> dirs(models_dirs.begin(), models_dirs.end());
    dirs.push_back(perception::userModelsDir());
    auto info = unwrap(perception::resolveModel(model, dirs));
    mapping_ =
        unwrap(perception::loadLabelMappingFor(info.manifest.label_set, info.manifest.num_classes));
    perception::OnnxSegmenterOptions options;
    options.num_threads = threads;
    options.validate_on_load = true;
    segmenter_ = unwrap(perception::createOnnxSegmenter(info, options));
    name_ = info.manifest.name;
  }

  py::dict segment(const py::handle& image_obj) {
    const Image<Rgb8> image = rgbImageArg(image_obj, "image");
    Expected<perception::CategorySegmentation> s = [&] {
      py::gil_scoped_release release;
      const std::lock_guard lock(mutex_);
      return perception::segmentCategories(*segmenter_, image, mapping_);
    }();
    return segmentationToDict(unwrap(std::move(s)));
  }

  [[nodiscard]] const std::string& name() const { return name_; }

 private:
  std::unique_ptr<perception::Segmenter> segmenter_;
  perception::LabelMapping mapping_;
  std::string name_;
  std::mutex mutex_;
};

py::dict denseCrf(const py::handle& image_obj, const py::handle& probabilities_obj, int iterations,
                  const std::string& mode, bool keep_unknown) {
  const Image<Rgb8> image = rgbImageArg(image_obj, "image");
  const int h = image.height(), w = image.width();
  const auto p = checkedArray<float>(probabilities_obj, "probabilities",
                                     {perception::kNumCategoryPlanes, h, w});
  if (iterations < 0 || iterations > 100) valueError("iterations: must be in [0, 100]");
  perception::CrfRefinementOptions options;
  options.crf.iterations = iterations;
  if (mode == "lab") {
    options.crf.pairwise = perception::CrfPairwise::kLabBell;
  } else if (mode != "rgb") {
    valueError(fmt::format("mode: '{}' is not 'rgb' or 'lab'", mode));
  }
  options.unknown =
      keep_unknown ? perception::UnknownPolicy::kKeep : perception::UnknownPolicy::kFill;
  perception::CategorySegmentation s;
  s.width_px = w;
  s.height_px = h;
  s.probabilities.assign(p.data(), p.data() + p.size());
  for (std::size_t i = 0; i < static_cast<std::size_t>(w) * h; ++i) {
    float sum = 0.0f;
    for (int k = 0; k < perception::kNumCategoryPlanes; ++k) {
      const float v = s.probabilities[static_cast<std::size_t>(k) * w * h + i];
      if (!(v >= 0.0f && v <= 1.0f)) valueError("probabilities: values must be in [0, 1]");
      sum += v;
    }
    if (std::abs(sum - 1.0f) > 1e-3f) {
      valueError(
          fmt::format("probabilities: pixel {} sums to {} (each pixel must sum to 1)", i, sum));
    }
  }
  perception::updateLabelsFromProbabilities(s);
  Expected<perception::CategorySegmentation> refined = [&] {
    py::gil_scoped_release release;
    return perception::refineWithDenseCrf(image, s, options);
  }();
  return segmentationToDict(unwrap(std::move(refined)));
}

/// A Frame from numpy arrays: depth (H,W) float32 metres, color (H,W,3) uint8 or None, K (3,3)
/// float64 pinhole, T_world_sensor (4,4) float64 rigid, labels (H,W) uint8 or None. Copies the
/// images (the frame outlives the call in a session's queue).
Frame frameFromArrays(const py::handle& depth_obj, const py::handle& color_obj,
                      const py::handle& K_obj, const py::handle& T_obj,
                      const py::handle& labels_obj, std::size_t index) {
  const auto depth = checkedArray<float>(depth_obj, "depth_m", {-1, -1});
  const auto h = static_cast<int>(depth.shape(0)), w = static_cast<int>(depth.shape(1));
  const auto K = checkedArray<double>(K_obj, "K", {3, 3});
  const auto T = checkedArray<double>(T_obj, "T_world_sensor", {4, 4});
  Frame f;
  f.index = index;
  f.source = fmt::format("frame {}", index);
  f.depth_m = Image<float>(w, h);
  std::memcpy(f.depth_m.data(), depth.data(), f.depth_m.size() * sizeof(float));
  if (!color_obj.is_none()) {
    const auto color = checkedArray<std::uint8_t>(color_obj, "color", {h, w, 3});
    f.color = Image<Rgb8>(w, h);
    std::memcpy(f.color.data(), color.data(), f.color.size() * 3);
  }
  if (!labels_obj.is_none()) {
    const auto labels = checkedArray<std::uint8_t>(labels_obj, "labels", {h, w});
    f.categories = Image<std::uint8_t>(w, h);
    std::memcpy(f.categories.data(), labels.data(), f.categories.size());
  }
  const double* k = K.data();
  if (k[1] != 0 || k[3] != 0 || k[6] != 0 || k[7] != 0 || k[8] != 1)
    valueError("K: expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]");
  f.intrinsics = {w, h, k[0], k[4], k[2], k[5]};
  if (const Status s = f.intrinsics.validate("K"); !s) valueError(s.error().message);
  Eigen::Matrix4d T_m;
  const double* t = T.data();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T_m(r, c) = t[4 * r + c];
  auto pose = rigidTransformFromMatrix(T_m, "T_world_sensor");
  if (!pose) valueError(pose.error().message);
  f.T_W_S = *pose;
  return f;
}

class Mapper {
 public:
  Mapper(double resolution_m, double max_range_m, double min_depth_m, double max_depth_m,
         int stride_px, bool exact_rays, int threads, const std::optional<std::string>& model,
         const std::optional<std::string>& config, int cnn_threads) {
    if (model || config) {
      // The perception chain of `sonomap map`: its config's perception section (or the
      // defaults), the model and DNN threads given here winning.
      pipeline::MapConfig run;
      if (config) run = unwrap(pipeline::loadMapConfig(*config));
      if (model) run.perception.model = *model == "default" ? std::string() : *model;
      if (cnn_threads > 0) run.perception.cnn_threads = cnn_threads;
      run.perception.enabled = true;
      if (const Status s = run.validate(); !s) valueError(s.error().message);
      std::string warning;
      labeling_ = unwrap(pipeline::PerceptionLabeling::create(run.perception, &warning));
      if (!labeling_) throw LibraryError(warning);
      labeler_ = labeling_->labeler();
    }
    map::MapOptions mo;
    mo.resolution_m = resolution_m;
    check(mo.validate());
    if (stride_px < 1) valueError("stride_px: must be >= 1");
    if (threads < 1) valueError("threads: must be >= 1");
    if (!(min_depth_m >= 0 && max_depth_m > min_depth_m))
      valueError("min_depth_m / max_depth_m: need 0 <= min_depth_m < max_depth_m");
    map_ = std::make_shared<map::VoxelMap>(mo);
    cloud_.stride_px = stride_px;
    cloud_.min_depth_m = min_depth_m;
    cloud_.max_depth_m = max_depth_m;
    integration_.max_range_m = max_range_m;
    integration_.threads = threads;
    integration_.ray_subsampling =
        exact_rays ? map::RaySubsampling::kNone : map::RaySubsampling::kPerEndpointOctant;
  }

  py::dict addFrame(const py::handle& depth_obj, const py::handle& color_obj,
                    const py::handle& K_obj, const py::handle& T_obj,
                    const py::handle& labels_obj) {
    if (!labels_obj.is_none() && labeler_)
      valueError("labels: this Mapper labels frames with its network (model=...)");
    const Frame f = frameFromArrays(depth_obj, color_obj, K_obj, T_obj, labels_obj, frames_);
    map::ScanStats s;
    io::CloudStats cloud_stats;
    {
      auto scan = pipeline::frameToWorldScan(f, cloud_, labeler_);
      if (!scan) {
        throw LibraryError(scan.error().message);
      }
      cloud_stats = scan->cloud_stats;
      s = map_->integrateScan(scan->origin_W, scan->cloud_W, integration_);
    }
    ++frames_;
    return py::dict("points"_a = s.points, "hit_voxels"_a = s.hit_voxels,
                    "free_voxels"_a = s.free_voxels, "skipped_nonfinite"_a = s.skipped_nonfinite,
                    "invalid_depth"_a = cloud_stats.invalid_depth,
                    "out_of_depth_range"_a = cloud_stats.out_of_range);
  }

  [[nodiscard]] const MapPtr& map() const { return map_; }
  [[nodiscard]] std::size_t frames() const { return frames_; }
  [[nodiscard]] py::object labels() const {
    if (!labeling_) return py::none();
    return py::str(labeling_->description());
  }

 private:
  std::shared_ptr<pipeline::PerceptionLabeling> labeling_;
  pipeline::CloudLabeler labeler_;
  MapPtr map_;
  io::CloudOptions cloud_;
  map::IntegrationOptions integration_;
  std::size_t frames_ = 0;
};

/// sonomap.Session: the mapping run of `sonomap map` (pipeline::MappingSession) fed from numpy.
class Session {
 public:
  Session(const py::object& config, const py::kwargs& sections) {
    const py::object dumps = py::module_::import("json").attr("dumps");
    pipeline::MapConfig run;
    if (py::isinstance<py::dict>(config)) {
      run = unwrap(pipeline::parseMapConfig(py::str(dumps(config)).cast<std::string>(),
                                            "Session(config={...})"));
    } else if (!config.is_none()) {
      run = unwrap(pipeline::loadMapConfig(py::str(config).cast<std::string>()));
    }
    if (!sections.empty()) {
      run = unwrap(pipeline::parseMapConfig(py::str(dumps(sections)).cast<std::string>(),
                                            "Session(**options)", run));
    }
    std::string warning;
    Expected<std::unique_ptr<pipeline::MappingSession>> created = [&] {
      py::gil_scoped_release release;  // loading a network takes a while
      return pipeline::MappingSession::create(run, {}, &warning);
    }();
    session_ = unwrap(std::move(created));
    if (!warning.empty()) {
      py::module_::import("warnings").attr("warn")("sonomap.Session: " + warning);
    }
    config_ = std::move(run);
  }

  void addFrame(const py::handle& depth_obj, const py::handle& color_obj, const py::handle& K_obj,
                const py::handle& T_obj, const py::handle& labels_obj) {
    Frame f = frameFromArrays(depth_obj, color_obj, K_obj, T_obj, labels_obj, frames_);
    Status added;
    {
      // The session's map is its own until finish(): no Python object sees it meanwhile.
      py::gil_scoped_release release;
      const std::lock_guard lock(mutex_);
      added = session_->addFrame(std::move(f));
    }
    check(added);
    ++frames_;
  }

  MapPtr snapshot() const {
    py::gil_scoped_release release;
    return std::make_shared<map::VoxelMap>(session_->snapshot());
  }

  MapPtr finish() {
    Expected<pipeline::SessionStats> stats = [&] {
      py::gil_scoped_release release;
      const std::lock_guard lock(mutex_);
      return session_->finish();
    }();
    stats_ = unwrap(std::move(stats));
    // The Map shares the session's map (and keeps the session alive): no copy.
    return MapPtr(session_, const_cast<map::VoxelMap*>(&session_->map()));
  }

  py::list writeOutputs(const std::string& dir) const {
    Expected<pipeline::MapOutputs> outputs = [&] {
      py::gil_scoped_release release;
      std::error_code ec;
      std::filesystem::create_directories(dir, ec);
      if (ec) return Expected<pipeline::MapOutputs>(makeError("{}: {}", dir, ec.message()));
      return session_->writeOutputs(dir);
    }();
    py::list files;
    for (const auto& f : unwrap(std::move(outputs)).files) files.append(f);
    return files;
  }

  [[nodiscard]] py::object stats() const {
    if (!stats_) return py::none();
    const auto& s = *stats_;
    py::dict d("realtime"_a = s.realtime, "frames_added"_a = s.frames_added,
               "frames_integrated"_a = s.frames_integrated, "points"_a = s.points,
               "wall_s"_a = s.wall_s);
    if (s.realtime) {
      d["frames_dropped"] = s.live.frames_dropped;
      d["keyframes_labelled"] = s.live.keyframes_labelled;
    } else {
      d["integrate_s"] = s.offline.integrate_s;
      d["load_s"] = s.offline.load_s;
    }
    return d;
  }
  [[nodiscard]] std::string config() const { return pipeline::mapConfigToYaml(config_); }
  [[nodiscard]] std::size_t frames() const { return frames_; }
  [[nodiscard]] py::object labels() const {
    if (!session_->labeling()) return py::none();
    return py::str(session_->labeling()->description());
  }

 private:
  std::shared_ptr<pipeline::MappingSession> session_;
  pipeline::MapConfig config_;
  std::mutex mutex_;  // one addFrame / finish at a time (Python threads)
  std::optional<pipeline::SessionStats> stats_;
  std::size_t frames_ = 0;
};

}  // namespace
}  // namespace sonomap::python

namespace sonomap::python {
/// An installed module (<prefix>/lib/python3.X/dist-packages/sonomap*.so) reads the data files
/// installed with it, <prefix>/share/sonomap, not the source tree it was built from;
/// $SONOMAP_DATA still wins.
void useInstalledDataFolder() {
  if (const char* env = std::getenv("SONOMAP_DATA"); env != nullptr && *env != '\0') return;
  Dl_info info{};
  if (::dladdr(reinterpret_cast<void*>(&useInstalledDataFolder), &info) == 0 ||
      info.dli_fname == nullptr)
    return;
  std::error_code ec;
  const auto module = std::filesystem::canonical(info.dli_fname, ec);
  if (ec) return;
  const auto data =
      module.parent_path().parent_path().parent_path().parent_path() / "share" / "sonomap";
  if (std::filesystem::is_regular_file(data / "materials" / "materials.json", ec)) {
    ::setenv("SONOMAP_DATA", data.c_str(), 1);
  }
}
}  // namespace sonomap::python

PYBIND11_MODULE(sonomap, m) {
  using namespace sonomap;
  using namespace sonomap::python;
  useInstalledDataFolder();
  m.doc() = "sonomap: 3-D occupancy maps with acoustic materials, room acoustics and simulation.";

  m.def(
      "data_dir", [] { return dataDir().string(); },
      "The folder of sonomap's data files (material database, label maps, model manifests): "
      "$SONOMAP_DATA, else <prefix>/share/sonomap for an installed module, else the source tree's "
      "data/.");
  py::register_exception<LibraryError>(m, "Error", PyExc_RuntimeError);
  m.attr("Error").attr("__doc__") =
      "An error reported by the sonomap library (bad file, bad options, ...).";

  py::class_<map::VoxelMap, MapPtr>(m, "Map",
                                    "An occupancy map with colors and material histograms.")
      .def(py::init([](double resolution_m) {
             map::MapOptions o;
             o.resolution_m = resolution_m;
             check(o.validate());
             return std::make_shared<map::VoxelMap>(o);
           }),
           "resolution_m"_a = 0.05, "An empty map with the given voxel size (metres).")
      .def(
          "save",
          [](const map::VoxelMap& self, const std::string& path) {
            check(map::saveMap(self, path));
          },
          "path"_a, "Writes the map as a .smap file (atomically).")
      .def_property_readonly("resolution_m", &map::VoxelMap::resolution_m,
                             "Voxel edge length, metres.")
      .def("bounds", &boundsDict,
           "Bounds of the occupied voxels: dict(min_m, max_m, min_key, max_key) (outer corners in "
           "metres, inclusive keys); an empty dict for a map without occupied voxels.")
      .def_property_readonly("occupied_count",
                             [](const map::VoxelMap& self) { return self.stats().occupied_voxels; })
      .def_property_readonly("free_count",
                             [](const map::VoxelMap& self) { return self.stats().free_voxels; })
      .def_property_readonly("observed_count",
                             [](const map::VoxelMap& self) { return self.stats().observed_voxels; })
      .def(
          "stats",
          [](const map::VoxelMap& self) {
            const auto s = self.stats();
            return py::dict(
                "blocks"_a = s.blocks, "observed_voxels"_a = s.observed_voxels,
                "occupied_voxels"_a = s.occupied_voxels, "free_voxels"_a = s.free_voxels,
                "attribute_voxels"_a = s.attribute_voxels, "memory_bytes"_a = s.memory_bytes);
          },
          "Counts and memory of the map as a dict.")
      .def("voxels", &voxelArrays,
           "The occupied voxels as numpy arrays (copies): centers (N,3) float64 [m], keys (N,3) "
           "int32, log_odds (N,) float32, colors (N,3) uint8, material (N,) uint8 (255 unknown), "
           "confidence (N,) float32, histograms (N,9) uint16 (bins 0-7 categories, 8 unknown). "
           "Ordered by block key, then x-fastest inside each 8^3 block.")
      .def("occupancy_at", &occupancyAt, "points"_a,
           "Occupancy probability of the voxel containing each point ((N,3) or (3,)); NaN where "
           "unknown.")
      .def("material_at", &materialAt, "points"_a,
           "Material category of the voxel containing each point; 255 where unknown or never hit.")
      .def(
          "cast_ray", &castRay, "origin"_a, "direction"_a, "max_range"_a,
          "Center (3,) of the first occupied voxel along the ray, or None within max_range metres.")
      .def("acoustics", &roomAcoustics, "temperature_c"_a = 20.0, "humidity_percent"_a = 50.0,
           "pressure_kpa"_a = 101.325, "air_absorption"_a = true, "envelope"_a = true,
           "complete_objects"_a = true, "unknown_material"_a = "", "materials"_a = py::none(),
           "assignment"_a = py::none(),
           "The room acoustics report (as `sonomap acoustics --json`) as a dict.")
      .def("__repr__", [](const map::VoxelMap& self) {
        return fmt::format("<sonomap.Map resolution_m={} occupied={}>", self.resolution_m(),
                           self.stats().occupied_voxels);
      });

  m.def(
      "load_map",
      [](const std::string& path) {
        return std::make_shared<map::VoxelMap>(unwrap(map::loadMap(path)));
      },
      "path"_a, "Reads a .smap map file; raises sonomap.Error naming the problem.");

  m.def(
      "simulate", &simulate, "map"_a, "sources"_a, "receivers"_a, "rays"_a = 100000, "order"_a = 3,
      "duration_s"_a = 2.0, "seed"_a = 1, "threads"_a = 0, "temperature_c"_a = 20.0,
      "humidity_percent"_a = 50.0, "pressure_kpa"_a = 101.325, "air_absorption"_a = true,
      "envelope"_a = true, "complete_objects"_a = true, "scattering"_a = 0.1,
      "impulse_responses"_a = true, "unknown_material"_a = "", "materials"_a = py::none(),
      "assignment"_a = py::none(),
      "Image sources + ray tracing between every source and receiver ((N,3) positions, metres). "
      "Returns the `sonomap simulate --json` dict plus impulse_responses (list of float32 arrays, "
      "source-major) and sample_rate_hz.");

  m.def("trace", &traceReflections, "map"_a, "origin"_a, "direction"_a, "bounces"_a = 3,
        "max_distance_m"_a = 100.0, "air_absorption"_a = true, "temperature_c"_a = 20.0,
        "humidity_percent"_a = 50.0, "pressure_kpa"_a = 101.325, "envelope"_a = true,
        "complete_objects"_a = true, "scattering"_a = 0.1, "unknown_material"_a = "",
        "materials"_a = py::none(), "assignment"_a = py::none(),
        "An acoustic ray from a microphone at origin along direction ((3,) vector, or "
        "(azimuth_deg, elevation_deg)), reflected specularly up to `bounces` times: the "
        "segments of `sonomap trace --json` (start, end, length_m, distance_m, reflects, "
        "escaped, energy per band, and material, plane, normal where it reflects).");

  py::class_<Dataset>(m, "Dataset", "A random-access sequence of RGB-D frames.")
      .def("__len__", [](const Dataset& d) { return d.source->size(); })
      .def("__getitem__", &Dataset::read, "position"_a,
           "Frame dict: depth (H,W) float32 [m], color (H,W,3) uint8 or None, labels (H,W) uint8 "
           "or None, K (3,3), pose (4,4) T_world_sensor, index, timestamp_s, source.")
      .def("__iter__",
           [](py::object self) {
             return py::module_::import("builtins")
                 .attr("map")(self.attr("__getitem__"),
                              py::module_::import("builtins").attr("range")(py::len(self)));
           })
      .def_property_readonly("description",
                             [](const Dataset& d) { return d.source->description(); });

  m.def(
      "open_dataset",
      [](const std::string& path, const std::string& depth_topic, const std::string& color_topic,
         const std::string& camera_info_topic, const std::string& world_frame,
         const std::string& sensor_frame) {
        io::BagOptions bag;
        bag.depth_topic = depth_topic;
        bag.color_topic = color_topic;
        bag.camera_info_topic = camera_info_topic;
        bag.world_frame = world_frame;
        bag.sensor_frame = sensor_frame;
        return Dataset{unwrap(io::openDataset(path, bag))};
      },
      "path"_a, py::kw_only(), "depth_topic"_a = io::BagOptions{}.depth_topic,
      "color_topic"_a = io::BagOptions{}.color_topic,
      "camera_info_topic"_a = io::BagOptions{}.camera_info_topic, "world_frame"_a = "",
      "sensor_frame"_a = "",
      "Opens a dataset folder (7-Scenes, TUM RGB-D), a ROS bag (the keywords name its topics and "
      "TF frames; empty frames: the root of the sensor's TF tree, the depth images' frame_id) or "
      "'synthetic:office[:N]' (as the CLI).");

  py::class_<PySegmenter>(m, "Segmenter",
                          "A segmentation network (sonomap models list) mapping pixels to the 8 "
                          "acoustic categories, as `sonomap segment` (no CRF).")
      .def(py::init<const std::string&, int, const std::vector<std::string>&>(),
           "model"_a = perception::kDefaultModelName, "threads"_a = 2,
           "models_dirs"_a = std::vector<std::string>{},
           "Loads a model by name, manifest or .onnx path; searched in models_dirs, the user "
           "folder, $SONOMAP_MODELS and ../shared/models.")
      .def("segment", &PySegmenter::segment, "image"_a,
           "Segments an RGB image (H,W,3) uint8: dict(labels (H,W) uint8 category ids, 255 "
           "unknown; confidence (H,W) float32; probabilities (9,H,W) float32, the 8 categories "
           "then unknown).")
      .def_property_readonly("model", &PySegmenter::name);
  m.def(
      "segment",
      [](const py::handle& image, const std::string& model) {
        return PySegmenter(model, 2, {}).segment(image);
      },
      "image"_a, "model"_a = perception::kDefaultModelName,
      "One-off segmentation (loads the model each call; keep a Segmenter for many images).");
  m.def("dense_crf", &denseCrf, "image"_a, "probabilities"_a, "iterations"_a = 5, "mode"_a = "rgb",
        "keep_unknown"_a = false,
        "The dense CRF (Kraehenbuehl & Koltun; mode 'lab': Bell et al. 2015) on per-pixel "
        "probabilities (9,H,W) float32 of an RGB image (H,W,3) uint8, with densecrf's parameters: "
        "dict(labels, confidence, probabilities) as Segmenter.segment. keep_unknown: a 9-label "
        "CRF that keeps 'unknown'; else its probability is spread over the 8 categories.");

  py::class_<Session>(m, "Session",
                      "One mapping run of `sonomap map` (config, perception chain, real-time "
                      "worker, guards) fed with numpy frames.")
      .def(py::init<const py::object&, const py::kwargs&>(), "config"_a = py::none(),
           "config: a `sonomap map` YAML file or a dict of its sections; keyword arguments are "
           "sections too (map={'resolution_m': 0.05}, realtime={'enabled': True}, ...) and win "
           "over config key by key. With perception on (the default) frames are labelled by the "
           "network; perception={'enabled': False} maps geometry (and frames' own labels) only.")
      .def("add_frame", &Session::addFrame, "depth_m"_a, "color"_a, "K"_a, "T_world_sensor"_a,
           "labels"_a = py::none(),
           "Adds one frame (depth (H,W) float32 metres, color (H,W,3) uint8, K (3,3) float64, "
           "T_world_sensor (4,4) float64, labels (H,W) uint8 category ids or None). Offline it "
           "is labelled and back-projected now and integrated while the next one is prepared; "
           "in real time it is queued (the oldest frame is dropped when the mapper falls "
           "behind). The GIL is released meanwhile.")
      .def("snapshot", &Session::snapshot, "A copy of the map as it is now.")
      .def("finish", &Session::finish,
           "Integrates what is queued and returns the map (shared with the session).")
      .def("write_outputs", &Session::writeOutputs, "dir"_a,
           "After finish(): writes the run's outputs (map.smap, exports, mesh, acoustics.json, "
           "renders, config.yaml) into dir as `sonomap map` does; returns the file names.")
      .def_property_readonly("stats", &Session::stats, "The run's counts after finish(), or None.")
      .def_property_readonly("config", &Session::config, "The effective config as YAML.")
      .def_property_readonly("frames", &Session::frames)
      .def_property_readonly("labels", &Session::labels,
                             "What labels the frames (as `sonomap map` prints it), or None.");

  py::class_<Mapper>(m, "Mapper", "Integrates RGB-D frames into a Map as `sonomap map` does.")
      .def(py::init<double, double, double, double, int, bool, int,
                    const std::optional<std::string>&, const std::optional<std::string>&, int>(),
           "resolution_m"_a = 0.05, "max_range_m"_a = -1.0, "min_depth_m"_a = 0.1,
           "max_depth_m"_a = 4.0, "stride_px"_a = 1, "exact_rays"_a = false, "threads"_a = 2,
           "model"_a = py::none(), "config"_a = py::none(), "cnn_threads"_a = 0,
           "Options as the CLI's (map.resolution_m, map.max_range_m, input.*, map.exact_rays, "
           "map.threads). model (a name, or 'default') or config (a `sonomap map` YAML file, its "
           "perception section) labels every frame with the network chain of `sonomap map`; "
           "cnn_threads > 0 overrides perception.cnn_threads.")
      .def("add_frame", &Mapper::addFrame, "depth_m"_a, "color"_a, "K"_a, "T_world_sensor"_a,
           "labels"_a = py::none(),
           "Back-projects one frame (depth (H,W) float32 metres, color (H,W,3) uint8, K (3,3) "
           "float64, "
           "T_world_sensor (4,4) float64, labels (H,W) uint8 category ids) and integrates it. "
           "Returns "
           "the scan's counts.")
      .def("finish", &Mapper::map, "The map built so far (shared with .map).")
      .def_property_readonly("map", &Mapper::map)
      .def_property_readonly("frames", &Mapper::frames)
      .def_property_readonly("labels", &Mapper::labels,
                             "What labels the frames (as `sonomap map` prints it), or None.");
}
