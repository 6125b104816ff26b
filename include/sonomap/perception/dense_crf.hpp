#pragma once
// Fully connected CRF over the pixels of an image with Gaussian edge potentials and Potts
// compatibility, solved by mean-field inference on permutohedral lattices (Kraehenbuehl &
// Koltun 2011). Used to label every pixel from per-class network scores, including the pixels
// the network left unknown (uniform unary).

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <vector>

#include "sonomap/core/error.hpp"
#include "sonomap/core/image.hpp"

namespace sonomap::perception {

/// Which pairwise model the CRF uses.
enum class CrfPairwise {
  /// DenseCRF's default pair of kernels: a smoothness kernel on pixel position and an
  /// appearance (bilateral) kernel on position and RGB.
  kRgbBilateral,
  /// Bell et al. 2015 (MINC): one bilateral kernel on position relative to the smaller image
  /// dimension and CIELAB color, f_i = [x/(theta_p d), y/(theta_p d), L/theta_L, a/theta_ab,
  /// b/theta_ab], with Potts weight w_p.
  kLabBell,
};

struct DenseCrfOptions {
  int iterations = 5;  ///< mean-field iterations; 0 returns the softmax of the unary

  // kRgbBilateral: DenseCRF's defaults (addPairwiseGaussian(3, 3, 3), addPairwiseBilateral(80,
  // 80, 13, 13, 13, im, 10)).
  float gaussian_sxy_px = 3.0f;    ///< smoothness kernel std dev, pixels
  float gaussian_compat = 3.0f;    ///< smoothness kernel Potts weight
  float bilateral_sxy_px = 80.0f;  ///< appearance kernel position std dev, pixels
  float bilateral_srgb = 13.0f;    ///< appearance kernel color std dev, 8-bit RGB units
  float bilateral_compat = 10.0f;  ///< appearance kernel Potts weight

  CrfPairwise pairwise = CrfPairwise::kRgbBilateral;

  // kLabBell: the values the MINC authors' released segmentation demo passes as w_p, theta_p,
  // theta_L, theta_ab (see docs/crf.md for the source and the conventions).
  float lab_weight = 5.0f;    ///< w_p, Potts weight of the LAB bilateral kernel
  float lab_theta_p = 0.1f;   ///< position std dev as a fraction of min(width, height)
  float lab_theta_l = 20.0f;  ///< CIELAB L* std dev (L* in [0, 100])
  float lab_theta_ab = 5.0f;  ///< CIELAB a*, b* std dev

  // Position kernel (with either pairwise model, when the caller passes pixel positions): a
  // bilateral kernel over pixel position and the sensor-frame 3-D point behind each pixel, so
  // labels spread along surfaces and stop at depth edges, not only at color edges.
  float position_weight = 0.0f;   ///< Potts weight; 0: off
  float position_sxy_px = 20.0f;  ///< pixel position std dev
  float position_sxyz_m = 0.1f;   ///< 3-D position std dev, metres
};

struct CrfResult {
  Image<std::uint8_t> labels;        ///< arg-max label per pixel (lowest label on ties)
  std::vector<float> probabilities;  ///< [label][y][x] mean-field marginals, sum 1 per pixel
};

/// Runs the CRF. `unary`: num_labels planes of H x W, [label][y][x], negative
/// log-probabilities (the densecrf convention); a pixel with equal values in every plane has no
/// opinion and takes its label from its neighbours. Errors: empty image, num_labels outside
/// [1, 255], unary size != num_labels * W * H, non-finite unary values, iterations < 0, kernel
/// parameters that are not finite and positive, positions of the wrong size.
/// `positions_m`: empty, or 3 floats per pixel ([y][x][xyz], sensor frame, metres) for the
/// position kernel; a pixel without a point (NaN) takes part in it only with other such pixels.
[[nodiscard]] Expected<CrfResult> runDenseCrf(const Image<Rgb8>& image,
                                              std::span<const float> unary, int num_labels,
                                              const DenseCrfOptions& options = {},
                                              std::span<const float> positions_m = {});

/// CIELAB (L* in [0, 100], a*, b*) of an sRGB color, D65 white, as skimage.color.rgb2lab
/// (which the MINC CRF used).
[[nodiscard]] std::array<float, 3> srgbToCielab(Rgb8 color);

/// The CRF split in two for callers that time or reuse the parts: `build` constructs the
/// kernels' lattices for one image (independent of the unary), `infer` runs mean field.
/// runDenseCrf(image, unary, L, o) == DenseCrf::build(image, L, o)->infer(unary).
class DenseCrf {
 public:
  [[nodiscard]] static Expected<DenseCrf> build(const Image<Rgb8>& image, int num_labels,
                                                const DenseCrfOptions& options = {},
                                                std::span<const float> positions_m = {});
  DenseCrf(DenseCrf&&) noexcept;
  DenseCrf& operator=(DenseCrf&&) noexcept;
  ~DenseCrf();

  /// Mean-field inference for one unary ([label][y][x], as in runDenseCrf).
  [[nodiscard]] Expected<CrfResult> infer(std::span<const float> unary) const;

  [[nodiscard]] int width() const;
  [[nodiscard]] int height() const;
  [[nodiscard]] int numLabels() const;
  /// Lattice vertices of each kernel (for benchmarks and docs).
  [[nodiscard]] std::vector<int> latticeVertexCounts() const;

 private:
  struct Impl;
  explicit DenseCrf(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// Reads a unary file: raw little-endian float32, num_labels planes of width x height,
/// [label][y][x]. Errors name the file: missing or unreadable, a size that is not
/// num_labels * width * height * 4 bytes (both numbers given), non-finite values.
[[nodiscard]] Expected<std::vector<float>> readUnaryFile(const std::filesystem::path& path,
                                                         int width, int height, int num_labels);
/// Writes `unary` in the readUnaryFile format, atomically.
[[nodiscard]] Status writeUnaryFile(const std::filesystem::path& path,
                                    std::span<const float> unary);

/// A deterministic noisy unary for `image` (for benchmarks and demos): labels from a coarse
/// color quantisation, probability 0.6 on the label, 30% of the pixels flipped to another.
[[nodiscard]] std::vector<float> syntheticUnary(const Image<Rgb8>& image, int num_labels,
                                                std::uint32_t seed = 1);

struct CrfBenchmark {
  int width_px = 0;
  int height_px = 0;
  int num_labels = 0;
  int iterations = 0;
  int repetitions = 0;
  std::vector<int> lattice_vertices;  ///< per kernel
  double build_ms_min = 0.0;          ///< lattices + normalisation
  double build_ms_median = 0.0;
  double infer_ms_min = 0.0;  ///< mean field + output
  double infer_ms_median = 0.0;
  double total_ms_min = 0.0;  ///< build + infer of one repetition
  double total_ms_median = 0.0;
  /// The same totals in CPU time of the calling thread: on a shared machine this is the time
  /// the work took on one core, without the waits for other processes that wall time includes.
  double total_cpu_ms_min = 0.0;
  double total_cpu_ms_median = 0.0;
  double build_cpu_ms_min = 0.0;
  double infer_cpu_ms_min = 0.0;
};

/// Times DenseCrf::build and infer on `image` with syntheticUnary, single-threaded, after one
/// warm-up run. Errors as DenseCrf::build, or repetitions < 1.
[[nodiscard]] Expected<CrfBenchmark> benchmarkDenseCrf(const Image<Rgb8>& image, int num_labels,
                                                       const DenseCrfOptions& options = {},
                                                       int repetitions = 5);

}  // namespace sonomap::perception
