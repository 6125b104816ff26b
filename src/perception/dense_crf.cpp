// Fully connected CRF, mean-field inference as in Kraehenbuehl & Koltun 2011 with the kernel
// normalisation of densecrf (NORMALIZE_SYMMETRIC): each kernel's message is
//   m_i = w * D^-1/2 K D^-1/2 Q,   D = diag(K 1),
// and an iteration sets Q_i = softmax(-unary_i + sum over kernels of m_i) (Potts: a label
// gains what its neighbours' agreement on it weighs).

#include "sonomap/perception/dense_crf.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include "sonomap/perception/permutohedral_lattice.hpp"

#if defined(__SSE2__)
#include <xmmintrin.h>
#endif

namespace sonomap::perception {
namespace {

constexpr int kMaxLabels = 255;
constexpr std::size_t kMaxPixels = std::size_t{1} << 26;  // 8192 x 8192

// Four-float vectors: SSE2 on x86-64 (always available there), plain arrays elsewhere.
#if defined(__SSE2__)
using Vec = __m128;
inline Vec vload(const float* p) { return _mm_loadu_ps(p); }
inline void vstore(float* p, Vec v) { _mm_storeu_ps(p, v); }
inline Vec vset(float x) { return _mm_set1_ps(x); }
inline Vec vadd(Vec a, Vec b) { return _mm_add_ps(a, b); }
inline Vec vsub(Vec a, Vec b) { return _mm_sub_ps(a, b); }
inline Vec vmul(Vec a, Vec b) { return _mm_mul_ps(a, b); }
inline Vec vmax(Vec a, Vec b) { return _mm_max_ps(a, b); }
inline Vec vdiv(Vec a, Vec b) { return _mm_div_ps(a, b); }
/// mask lanes (all bits set) from a, others from b.
inline Vec vselect(Vec mask, Vec a, Vec b) {
  return _mm_or_ps(_mm_and_ps(mask, a), _mm_andnot_ps(mask, b));
}
inline Vec vmask(bool l0, bool l1, bool l2, bool l3) {
  auto bits = [](bool on) { return on ? -1 : 0; };
  return _mm_castsi128_ps(_mm_set_epi32(bits(l3), bits(l2), bits(l1), bits(l0)));
}
/// Every lane = the max (sum) of the four lanes.
inline Vec vhmax(Vec v) {
  v = _mm_max_ps(v, _mm_shuffle_ps(v, v, _MM_SHUFFLE(2, 3, 0, 1)));
  return _mm_max_ps(v, _mm_shuffle_ps(v, v, _MM_SHUFFLE(1, 0, 3, 2)));
}
inline Vec vhsum(Vec v) {
  v = _mm_add_ps(v, _mm_shuffle_ps(v, v, _MM_SHUFFLE(2, 3, 0, 1)));
  return _mm_add_ps(v, _mm_shuffle_ps(v, v, _MM_SHUFFLE(1, 0, 3, 2)));
}
#else
struct Vec {
  float v[4];
};
template <typename Op>
inline Vec vmap(Vec a, Vec b, Op op) {
  Vec r;
  for (int i = 0; i < 4; ++i) r.v[i] = op(a.v[i], b.v[i]);
  return r;
}
inline Vec vload(const float* p) { return {{p[0], p[1], p[2], p[3]}}; }
inline void vstore(float* p, Vec v) { std::memcpy(p, v.v, sizeof(v.v)); }
inline Vec vset(float x) { return {{x, x, x, x}}; }
inline Vec vadd(Vec a, Vec b) {
  return vmap(a, b, [](float x, float y) { return x + y; });
}
inline Vec vsub(Vec a, Vec b) {
  return vmap(a, b, [](float x, float y) { return x - y; });
}
inline Vec vmul(Vec a, Vec b) {
  return vmap(a, b, [](float x, float y) { return x * y; });
}
inline Vec vmax(Vec a, Vec b) {
  return vmap(a, b, [](float x, float y) { return std::max(x, y); });
}
inline Vec vdiv(Vec a, Vec b) {
  return vmap(a, b, [](float x, float y) { return x / y; });
}
inline Vec vselect(Vec mask, Vec a, Vec b) {
  Vec r;
  for (int i = 0; i < 4; ++i) r.v[i] = mask.v[i] != 0.0f ? a.v[i] : b.v[i];
  return r;
}
inline Vec vmask(bool l0, bool l1, bool l2, bool l3) {
  return {{l0 ? 1.0f : 0.0f, l1 ? 1.0f : 0.0f, l2 ? 1.0f : 0.0f, l3 ? 1.0f : 0.0f}};
}
inline Vec vhmax(Vec v) {
  return vset(std::max(std::max(v.v[0], v.v[1]), std::max(v.v[2], v.v[3])));
}
inline Vec vhsum(Vec v) { return vset((v.v[0] + v.v[1]) + (v.v[2] + v.v[3])); }
#endif

// exp(x) for x <= 0: Cephes' expf range reduction and polynomial (relative error ~1e-7),
// exactly 0 below -87 where float exp turns denormal.
constexpr float kExpMin = -87.0f;
constexpr float kLog2e = 1.44269504088896341f;
constexpr float kLn2Hi = 0.693359375f;
constexpr float kLn2Lo = -2.12194440e-4f;
constexpr float kRoundMagic = 12582912.0f;  // 1.5 * 2^23: adding it rounds to an integer
constexpr float kExpP[6] = {1.9875691500e-4f, 1.3981999507e-3f, 8.3334519073e-3f,
                            4.1665795894e-2f, 1.6666665459e-1f, 5.0000001201e-1f};

inline float expNonPositive(float x) {
  if (x < kExpMin) return 0.0f;
  const float n = (x * kLog2e + kRoundMagic) - kRoundMagic;
  const float r = x - n * kLn2Hi - n * kLn2Lo;
  float p = kExpP[0];
  for (int i = 1; i < 6; ++i) p = p * r + kExpP[i];
  const float e = p * r * r + r + 1.0f;
  const auto exponent = static_cast<std::uint32_t>(static_cast<std::int32_t>(n) + 127);
  return e * std::bit_cast<float>(exponent << 23);
}

#if defined(__SSE2__)
inline Vec vexpNonPositive(Vec x) {
  const Vec lowest = vset(kExpMin);
  const Vec underflow = _mm_cmplt_ps(x, lowest);
  x = vmax(x, lowest);
  const Vec magic = vset(kRoundMagic);
  const Vec n = vsub(vadd(vmul(x, vset(kLog2e)), magic), magic);
  const Vec r = vsub(vsub(x, vmul(n, vset(kLn2Hi))), vmul(n, vset(kLn2Lo)));
  Vec p = vset(kExpP[0]);
  for (int i = 1; i < 6; ++i) p = vadd(vmul(p, r), vset(kExpP[i]));
  const Vec e = vadd(vadd(vmul(p, vmul(r, r)), r), vset(1.0f));
  const __m128i exponent = _mm_add_epi32(_mm_cvtps_epi32(n), _mm_set1_epi32(127));
  return _mm_andnot_ps(underflow, vmul(e, _mm_castsi128_ps(_mm_slli_epi32(exponent, 23))));
}
#else
inline Vec vexpNonPositive(Vec x) {
  for (float& v : x.v) v = expNonPositive(v);
  return x;
}
#endif

/// Layout of a row of `labels` values in `vecs` vectors: the last vector may hold pad lanes.
struct RowShape {
  int labels = 0;
  int vecs = 0;
  int full = 0;   // vectors without pad lanes
  Vec tail_mask;  // used lanes of the last vector
};

RowShape rowShape(int labels) {
  RowShape shape;
  shape.labels = labels;
  shape.vecs = (labels + 3) / 4;
  shape.full = labels / 4;
  const int tail = labels - 4 * (shape.vecs - 1);
  shape.tail_mask = vmask(tail > 0, tail > 1, tail > 2, tail > 3);
  return shape;
}

/// logits -> probabilities in registers; pad lanes become 0.
template <int kVecs>
inline void softmaxInPlace(Vec* x, const RowShape& shape) {
  const int vecs = kVecs > 0 ? kVecs : shape.vecs;
  const Vec minus_inf = vset(-std::numeric_limits<float>::infinity());
  if (shape.full < vecs) x[vecs - 1] = vselect(shape.tail_mask, x[vecs - 1], minus_inf);
  Vec m = x[0];
  for (int v = 1; v < vecs; ++v) m = vmax(m, x[v]);
  m = vhmax(m);
  Vec sum = vset(0.0f);
  for (int v = 0; v < vecs; ++v) {
    x[v] = vexpNonPositive(vsub(x[v], m));  // exp(-inf) = 0 for the pad lanes
    sum = vadd(sum, x[v]);
  }
  const Vec inv = vdiv(vset(1.0f), vhsum(sum));  // sum >= 1: the max lane is exp(0)
  for (int v = 0; v < vecs; ++v) x[v] = vmul(x[v], inv);
}

/// One kernel as the fused pass sees it: per-pixel vertices and (normalised) weights, the
/// blurred message values to slice from and the buffer to splat the new marginals into.
struct KernelPass {
  const std::uint32_t* vertex = nullptr;
  const float* weight = nullptr;
  int d1 = 0;
  const float* read = nullptr;  // nullptr: no message yet (the initial softmax)
  float* write = nullptr;       // nullptr: no splat (the last pass)
};

/// Where the last pass puts its marginals.
struct FinalOutput {
  std::uint8_t* labels = nullptr;
  float* probabilities = nullptr;  // [label][pixel]
};

/// One mean-field step for every pixel in a single sweep: logits = -unary + sum of the sliced
/// messages, softmax, then splat the new marginals for the next step (or write the result).
/// Fusing the three keeps the pixel's row in registers instead of three trips to memory.
template <int kVecs>
void meanFieldPass(std::size_t num_pixels, int stride, const RowShape& shape,
                   const float* neg_unary, const KernelPass* kernels, int num_kernels,
                   const FinalOutput& out) {
  constexpr int kCapacity = kVecs > 0 ? kVecs : 64;  // 64 vectors = 256 labels
  const int vecs = kVecs > 0 ? kVecs : shape.vecs;
  Vec x[kCapacity];
  for (std::size_t i = 0; i < num_pixels; ++i) {
    const float* u = neg_unary + i * stride;
    for (int v = 0; v < vecs; ++v) x[v] = vload(u + 4 * v);
    for (int k = 0; k < num_kernels; ++k) {
      const KernelPass& kp = kernels[k];
      if (kp.read == nullptr) continue;
      const std::uint32_t* vertex = kp.vertex + i * kp.d1;
      const float* weight = kp.weight + i * kp.d1;
      for (int j = 0; j < kp.d1; ++j) {
        const Vec w = vset(weight[j]);
        const float* src = kp.read + static_cast<std::size_t>(vertex[j]) * stride;
        for (int v = 0; v < vecs; ++v) x[v] = vadd(x[v], vmul(w, vload(src + 4 * v)));
      }
    }
    softmaxInPlace<kVecs>(x, shape);
    if (out.labels != nullptr) {
      alignas(16) float row[4 * kCapacity];
      for (int v = 0; v < vecs; ++v) vstore(row + 4 * v, x[v]);
      int best = 0;
      for (int l = 0; l < shape.labels; ++l) {
        out.probabilities[static_cast<std::size_t>(l) * num_pixels + i] = row[l];
        if (row[l] > row[best]) best = l;
      }
      out.labels[i] = static_cast<std::uint8_t>(best);
      continue;
    }
    for (int k = 0; k < num_kernels; ++k) {
      const KernelPass& kp = kernels[k];
      const std::uint32_t* vertex = kp.vertex + i * kp.d1;
      const float* weight = kp.weight + i * kp.d1;
      for (int j = 0; j < kp.d1; ++j) {
        const Vec w = vset(weight[j]);
        float* dst = kp.write + static_cast<std::size_t>(vertex[j]) * stride;
        for (int v = 0; v < vecs; ++v) vstore(dst + 4 * v, vadd(vload(dst + 4 * v), vmul(w, x[v])));
      }
    }
  }
}

void runMeanFieldPass(std::size_t num_pixels, int stride, const RowShape& shape,
                      const float* neg_unary, const KernelPass* kernels, int num_kernels,
                      const FinalOutput& out) {
  switch (shape.vecs) {
    case 1:
      meanFieldPass<1>(num_pixels, stride, shape, neg_unary, kernels, num_kernels, out);
      break;
    case 2:
      meanFieldPass<2>(num_pixels, stride, shape, neg_unary, kernels, num_kernels, out);
      break;
    case 3:
      meanFieldPass<3>(num_pixels, stride, shape, neg_unary, kernels, num_kernels, out);
      break;
    case 4:
      meanFieldPass<4>(num_pixels, stride, shape, neg_unary, kernels, num_kernels, out);
      break;
    default:
      meanFieldPass<0>(num_pixels, stride, shape, neg_unary, kernels, num_kernels, out);
      break;
  }
}

/// Sets flush-to-zero and denormals-are-zero for the scope (restored after). Marginals of
/// unlikely labels reach ~1e-38, and every product with them would otherwise take the slow
/// denormal path (~10x slower inference); flushing changes only values below 1.2e-38.
class FlushDenormals {
 public:
#if defined(__SSE2__)
  FlushDenormals() : saved_(_mm_getcsr()) { _mm_setcsr(saved_ | 0x8040u); }
  ~FlushDenormals() { _mm_setcsr(saved_); }

 private:
  unsigned int saved_;
#endif
};

bool positiveFinite(float v) { return std::isfinite(v) && v > 0.0f; }
bool nonNegativeFinite(float v) { return std::isfinite(v) && v >= 0.0f; }

Status validateOptions(const DenseCrfOptions& o) {
  if (o.iterations < 0) return makeError("dense CRF: iterations is {}, must be >= 0", o.iterations);
  if (o.pairwise == CrfPairwise::kRgbBilateral) {
    if (!positiveFinite(o.gaussian_sxy_px) || !positiveFinite(o.bilateral_sxy_px) ||
        !positiveFinite(o.bilateral_srgb)) {
      return makeError(
          "dense CRF: kernel standard deviations must be finite and > 0 (gaussian "
          "sxy {} px, bilateral sxy {} px, srgb {})",
          o.gaussian_sxy_px, o.bilateral_sxy_px, o.bilateral_srgb);
    }
    if (!nonNegativeFinite(o.gaussian_compat) || !nonNegativeFinite(o.bilateral_compat)) {
      return makeError(
          "dense CRF: kernel weights must be finite and >= 0 (gaussian {}, "
          "bilateral {})",
          o.gaussian_compat, o.bilateral_compat);
    }
  } else {
    if (!positiveFinite(o.lab_theta_p) || !positiveFinite(o.lab_theta_l) ||
        !positiveFinite(o.lab_theta_ab)) {
      return makeError(
          "dense CRF: LAB kernel standard deviations must be finite and > 0 "
          "(theta_p {}, theta_L {}, theta_ab {})",
          o.lab_theta_p, o.lab_theta_l, o.lab_theta_ab);
    }
    if (!nonNegativeFinite(o.lab_weight)) {
      return makeError("dense CRF: LAB kernel weight w_p is {}, must be finite and >= 0",
                       o.lab_weight);
    }
  }
  if (!nonNegativeFinite(o.position_weight) || !positiveFinite(o.position_sxy_px) ||
      !positiveFinite(o.position_sxyz_m)) {
    return makeError(
        "dense CRF: position kernel needs a finite weight >= 0 and finite std devs > 0 (weight "
        "{}, sxy {} px, sxyz {} m)",
        o.position_weight, o.position_sxy_px, o.position_sxyz_m);
  }
  return {};
}

}  // namespace

/// One Gaussian kernel: its lattice, whose point weights carry the symmetric normalisation
/// D^-1/2, and the factor (Potts weight x lattice scale) applied to the blurred values.
struct CrfKernel {
  PermutohedralLattice lattice;
  float factor = 1.0f;
};

struct DenseCrf::Impl {
  int width = 0;
  int height = 0;
  int num_labels = 0;
  int stride = 0;  // labels rounded up to a multiple of 4 (whole SIMD registers)
  int iterations = 0;
  std::vector<CrfKernel> kernels;
};

namespace {

Expected<CrfKernel> makeKernel(std::span<const float> features, int dims, float weight) {
  Expected<PermutohedralLattice> lattice = PermutohedralLattice::build(features, dims);
  if (!lattice) return Error{"dense CRF: " + lattice.error().message};
  CrfKernel kernel{std::move(lattice).value(), 1.0f};
  PermutohedralLattice& lat = kernel.lattice;
  const std::size_t n = lat.numPoints();

  // D = K 1 through the same lattice, so the normalised kernel is exactly symmetric.
  const RecycledVector<float> ones(n, 1.0f);
  RecycledVector<float> values(lat.vertexBufferRows(), 0.0f);
  RecycledVector<float> scratch(values.size(), 0.0f);
  RecycledVector<float> degree(n);
  const float* bary = lat.barycentricWeights().data();
  lat.splat(ones.data(), 1, bary, values.data());
  const float* blurred = lat.blur(values.data(), scratch.data(), 1);
  lat.slice(blurred, 1, bary, degree.data(), false);

  const float scale = lat.sliceScale();
  for (float& d : degree) d = 1.0f / std::sqrt(scale * d + 1e-20f);
  if (Status s = lat.scalePoints(degree); !s) return Error{"dense CRF: " + s.error().message};
  kernel.factor = weight * scale;
  return kernel;
}

}  // namespace

DenseCrf::DenseCrf(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DenseCrf::DenseCrf(DenseCrf&&) noexcept = default;
DenseCrf& DenseCrf::operator=(DenseCrf&&) noexcept = default;
DenseCrf::~DenseCrf() = default;

int DenseCrf::width() const { return impl_->width; }
int DenseCrf::height() const { return impl_->height; }
int DenseCrf::numLabels() const { return impl_->num_labels; }
std::vector<int> DenseCrf::latticeVertexCounts() const {
  std::vector<int> counts;
  for (const CrfKernel& k : impl_->kernels)
    counts.push_back(static_cast<int>(k.lattice.numVertices()));
  return counts;
}

Expected<DenseCrf> DenseCrf::build(const Image<Rgb8>& image, int num_labels,
                                   const DenseCrfOptions& options,
                                   std::span<const float> positions_m) {
  if (image.empty()) return makeError("dense CRF: the image is empty");
  if (!positions_m.empty() && positions_m.size() != image.size() * 3) {
    return makeError("dense CRF: {} position values for a {}x{} image, expected {}",
                     positions_m.size(), image.width(), image.height(), image.size() * 3);
  }
  if (image.size() > kMaxPixels) {
    return makeError("dense CRF: {}x{} image is larger than the {} pixels supported", image.width(),
                     image.height(), kMaxPixels);
  }
  if (num_labels < 1 || num_labels > kMaxLabels) {
    return makeError("dense CRF: {} labels, expected 1 to {}", num_labels, kMaxLabels);
  }
  if (Status status = validateOptions(options); !status) return status.error();

  auto impl = std::make_unique<Impl>();
  impl->width = image.width();
  impl->height = image.height();
  impl->num_labels = num_labels;
  impl->stride = (num_labels + 3) / 4 * 4;
  impl->iterations = options.iterations;

  const int w = image.width();
  const int h = image.height();
  const std::size_t n = image.size();
  auto add = [&](std::span<const float> features, int dims, float weight) -> Status {
    Expected<CrfKernel> kernel = makeKernel(features, dims, weight);
    if (!kernel) return kernel.error();
    impl->kernels.push_back(std::move(kernel).value());
    return {};
  };

  if (options.pairwise == CrfPairwise::kRgbBilateral) {
    if (options.gaussian_compat > 0.0f) {
      RecycledVector<float> features(n * 2);
      const float inv = 1.0f / options.gaussian_sxy_px;
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          const std::size_t i = static_cast<std::size_t>(y) * w + x;
          features[i * 2] = x * inv;
          features[i * 2 + 1] = y * inv;
        }
      }
      if (Status s = add(features, 2, options.gaussian_compat); !s) return s.error();
    }
    if (options.bilateral_compat > 0.0f) {
      RecycledVector<float> features(n * 5);
      const float inv_xy = 1.0f / options.bilateral_sxy_px;
      const float inv_rgb = 1.0f / options.bilateral_srgb;
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          const std::size_t i = static_cast<std::size_t>(y) * w + x;
          const Rgb8 c = image[i];
          float* f = features.data() + i * 5;
          f[0] = x * inv_xy;
          f[1] = y * inv_xy;
          f[2] = c.r * inv_rgb;
          f[3] = c.g * inv_rgb;
          f[4] = c.b * inv_rgb;
        }
      }
      if (Status s = add(features, 5, options.bilateral_compat); !s) return s.error();
    }
  } else if (options.lab_weight > 0.0f) {
    // Bell et al. 2015: position relative to the smaller image dimension, CIELAB color.
    RecycledVector<float> features(n * 5);
    const float inv_p = 1.0f / (options.lab_theta_p * static_cast<float>(std::min(w, h)));
    const float inv_l = 1.0f / options.lab_theta_l;
    const float inv_ab = 1.0f / options.lab_theta_ab;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * w + x;
        const std::array<float, 3> lab = srgbToCielab(image[i]);
        float* f = features.data() + i * 5;
        f[0] = x * inv_p;
        f[1] = y * inv_p;
        f[2] = lab[0] * inv_l;
        f[3] = lab[1] * inv_ab;
        f[4] = lab[2] * inv_ab;
      }
    }
    if (Status s = add(features, 5, options.lab_weight); !s) return s.error();
  }
  if (options.position_weight > 0.0f && !positions_m.empty()) {
    // Pixels without a point sit on a plane far behind every real point (z = 1 km): they
    // exchange labels with each other by pixel position only, never with real surfaces.
    constexpr float kNoPointZ_m = 1000.0f;
    RecycledVector<float> features(n * 5);
    const float inv_xy = 1.0f / options.position_sxy_px;
    const float inv_m = 1.0f / options.position_sxyz_m;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * w + x;
        const float* p = positions_m.data() + i * 3;
        const bool valid = std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
        float* f = features.data() + i * 5;
        f[0] = x * inv_xy;
        f[1] = y * inv_xy;
        f[2] = valid ? p[0] * inv_m : 0.0f;
        f[3] = valid ? p[1] * inv_m : 0.0f;
        f[4] = (valid ? p[2] : kNoPointZ_m) * inv_m;
      }
    }
    if (Status s = add(features, 5, options.position_weight); !s) return s.error();
  }
  return DenseCrf(std::move(impl));
}

Expected<CrfResult> DenseCrf::infer(std::span<const float> unary) const {
  const Impl& m = *impl_;
  const std::size_t n = static_cast<std::size_t>(m.width) * m.height;
  const int labels = m.num_labels;
  const int stride = m.stride;
  if (unary.size() != n * labels) {
    return makeError(
        "dense CRF: unary has {} values ({} bytes as float32), expected {} ({} labels "
        "x {}x{} pixels, {} bytes)",
        unary.size(), unary.size() * sizeof(float), n * labels, labels, m.width, m.height,
        n * labels * sizeof(float));
  }

  // [label][pixel] -> [pixel][label] rows, negated; pad lanes are never read as logits.
  RecycledVector<float> neg_unary(n * stride, 0.0f);
  for (int l = 0; l < labels; ++l) {
    const float* plane = unary.data() + static_cast<std::size_t>(l) * n;
    for (std::size_t i = 0; i < n; ++i) {
      const float u = plane[i];
      if (!std::isfinite(u)) {
        return makeError("dense CRF: unary value for label {} at pixel ({}, {}) is not finite", l,
                         i % m.width, i / m.width);
      }
      neg_unary[i * stride + l] = -u;
    }
  }

  const FlushDenormals flush_denormals;
  const RowShape shape = rowShape(labels);
  // Three vertex buffers per kernel: the blurred messages being sliced, the buffer the new
  // marginals are splatted into, and the blur's scratch.
  const int num_kernels = static_cast<int>(m.kernels.size());
  std::vector<std::array<RecycledVector<float>, 3>> buffers(m.kernels.size());
  std::vector<KernelPass> passes(m.kernels.size());
  for (int k = 0; k < num_kernels; ++k) {
    const PermutohedralLattice& lat = m.kernels[k].lattice;
    for (auto& b : buffers[k]) b.assign(lat.vertexBufferRows() * stride, 0.0f);
    passes[k] = {lat.vertexIndices().data(), lat.barycentricWeights().data(), lat.dims() + 1,
                 nullptr, nullptr};
  }
  // Points the kernel's write buffer at one not being read, zeroed.
  auto prepareWrite = [&](int k) {
    float* read = const_cast<float*>(passes[k].read);
    for (auto& b : buffers[k]) {
      if (b.data() != read) {
        std::fill(b.begin(), b.end(), 0.0f);
        passes[k].write = b.data();
        return;
      }
    }
  };

  CrfResult result;
  result.labels = Image<std::uint8_t>(m.width, m.height, 0);
  result.probabilities.resize(n * labels);
  const FinalOutput final_output{result.labels.data(), result.probabilities.data()};
  for (int it = 0; it <= m.iterations; ++it) {
    const bool last = it == m.iterations;
    for (int k = 0; k < num_kernels && !last; ++k) prepareWrite(k);
    runMeanFieldPass(n, stride, shape, neg_unary.data(), passes.data(), num_kernels,
                     last ? final_output : FinalOutput{});
    if (last) break;
    for (int k = 0; k < num_kernels; ++k) {
      const CrfKernel& kernel = m.kernels[k];
      float* splatted = passes[k].write;
      float* scratch = nullptr;
      for (auto& b : buffers[k]) {
        if (b.data() != splatted && b.data() != passes[k].read) scratch = b.data();
      }
      const std::size_t rows = kernel.lattice.vertexBufferRows();
      std::fill_n(scratch + (rows - 1) * stride, stride, 0.0f);  // its zero row
      float* blurred = kernel.lattice.blur(splatted, scratch, stride);
      const std::size_t count = (rows - 1) * stride;
      for (std::size_t i = 0; i < count; ++i) blurred[i] *= kernel.factor;
      passes[k].read = blurred;
      passes[k].write = nullptr;
    }
  }
  return result;
}

Expected<CrfResult> runDenseCrf(const Image<Rgb8>& image, std::span<const float> unary,
                                int num_labels, const DenseCrfOptions& options,
                                std::span<const float> positions_m) {
  Expected<DenseCrf> crf = DenseCrf::build(image, num_labels, options, positions_m);
  if (!crf) return crf.error();
  return crf->infer(unary);
}

}  // namespace sonomap::perception
