#pragma once
// Several exact DDA walks stepped together (SSE2, baseline on x86-64): each step of one ray
// depends on the previous one (tMax), and the axis choice of a single ray is a poorly
// predictable branch, so one ray at a time is latency- and misprediction-bound. Here four rays
// advance in lock step in two 2-lane vectors, with a branch-free axis choice (compare masks);
// a lane whose ray ends is refilled with the next ray. Every lane performs RayDda's arithmetic
// exactly (same double operations, same tie order, same stop rules), so the set of voxels
// marked is the one of the scalar walk, bit for bit.

#include <cstdint>
#include <span>

#include "sonomap/map/ray_traversal.hpp"

#if defined(__SSE2__) || defined(_M_X64)
#include <emmintrin.h>
#define SONOMAP_DDA_LANES_SSE2 1
#endif

namespace sonomap::map::detail {

/// A prepared walk in a dense grid: t_max / t_delta as RayDda, `delta` the linear-index step of
/// each axis (0 for an axis the ray does not move along), `index` the current voxel's linear
/// index, `target` the end voxel's.
struct LaneRay {
  double t_max[3];
  double t_delta[3];
  double length;
  std::int64_t delta[3];
  std::int64_t index;
  std::int64_t target;
};

/// Walks every ray and calls mark(linear_index) for each voxel after the first (the first voxel
/// of every ray is the origin's, which the caller marks once). `next(LaneRay&)` fills the next
/// ray and returns false when there are none left.
template <typename Next, typename Mark>
void walkLanes(Next&& next, Mark&& mark) {
#ifdef SONOMAP_DDA_LANES_SSE2
  constexpr int kPairs = 2;  // 2 vectors x 2 lanes
  struct alignas(16) Spill {
    double t0[2], t1[2], t2[2], d0[2], d1[2], d2[2], len[2];
    std::int64_t s0[2], s1[2], s2[2], idx[2], tgt[2];
  };
  Spill spill[kPairs];
  bool alive[kPairs][2];
  auto load = [](Spill& s, int lane, const LaneRay& r) {
    s.t0[lane] = r.t_max[0];
    s.t1[lane] = r.t_max[1];
    s.t2[lane] = r.t_max[2];
    s.d0[lane] = r.t_delta[0];
    s.d1[lane] = r.t_delta[1];
    s.d2[lane] = r.t_delta[2];
    s.len[lane] = r.length;
    s.s0[lane] = r.delta[0];
    s.s1[lane] = r.delta[1];
    s.s2[lane] = r.delta[2];
    s.idx[lane] = r.index;
    s.tgt[lane] = r.target;
  };
  auto kill = [](Spill& s, int lane) {
    // A dead lane: finite times that never grow, a negative length (always "done").
    s.t0[lane] = s.t1[lane] = s.t2[lane] = 0.0;
    s.d0[lane] = s.d1[lane] = s.d2[lane] = 0.0;
    s.len[lane] = -1.0;
    s.s0[lane] = s.s1[lane] = s.s2[lane] = 0;
    s.idx[lane] = 0;
    s.tgt[lane] = -1;
  };
  int live = 0;
  for (int p = 0; p < kPairs; ++p) {
    for (int lane = 0; lane < 2; ++lane) {
      LaneRay r;
      alive[p][lane] = next(r);
      if (alive[p][lane]) {
        load(spill[p], lane, r);
        ++live;
      } else {
        kill(spill[p], lane);
      }
    }
  }
  if (live == 0) return;

  struct Regs {
    __m128d t0, t1, t2, d0, d1, d2, len;
    __m128i s0, s1, s2, idx, tgt;
  };
  auto toRegs = [](const Spill& s) {
    Regs r;
    r.t0 = _mm_load_pd(s.t0);
    r.t1 = _mm_load_pd(s.t1);
    r.t2 = _mm_load_pd(s.t2);
    r.d0 = _mm_load_pd(s.d0);
    r.d1 = _mm_load_pd(s.d1);
    r.d2 = _mm_load_pd(s.d2);
    r.len = _mm_load_pd(s.len);
    r.s0 = _mm_load_si128(reinterpret_cast<const __m128i*>(s.s0));
    r.s1 = _mm_load_si128(reinterpret_cast<const __m128i*>(s.s1));
    r.s2 = _mm_load_si128(reinterpret_cast<const __m128i*>(s.s2));
    r.idx = _mm_load_si128(reinterpret_cast<const __m128i*>(s.idx));
    r.tgt = _mm_load_si128(reinterpret_cast<const __m128i*>(s.tgt));
    return r;
  };
  auto toSpill = [](const Regs& r, Spill& s) {
    _mm_store_pd(s.t0, r.t0);
    _mm_store_pd(s.t1, r.t1);
    _mm_store_pd(s.t2, r.t2);
    _mm_store_pd(s.d0, r.d0);
    _mm_store_pd(s.d1, r.d1);
    _mm_store_pd(s.d2, r.d2);
    _mm_store_pd(s.len, r.len);
    _mm_store_si128(reinterpret_cast<__m128i*>(s.s0), r.s0);
    _mm_store_si128(reinterpret_cast<__m128i*>(s.s1), r.s1);
    _mm_store_si128(reinterpret_cast<__m128i*>(s.s2), r.s2);
    _mm_store_si128(reinterpret_cast<__m128i*>(s.idx), r.idx);
    _mm_store_si128(reinterpret_cast<__m128i*>(s.tgt), r.tgt);
  };
  // One step of both lanes of a pair; returns the movemask of lanes whose walk is over.
  auto step = [](Regs& r) {
    // OctoMap's axis choice: x if t0 < t1 && t0 < t2; else y if !(t0 < t1) && t1 < t2; else z.
    const __m128d c01 = _mm_cmplt_pd(r.t0, r.t1);
    const __m128d c02 = _mm_cmplt_pd(r.t0, r.t2);
    const __m128d c12 = _mm_cmplt_pd(r.t1, r.t2);
    const __m128d m0 = _mm_and_pd(c01, c02);
    const __m128d m1 = _mm_andnot_pd(c01, c12);
    const __m128d m2 = _mm_andnot_pd(_mm_or_pd(m0, m1), _mm_castsi128_pd(_mm_set1_epi32(-1)));
    // t_max[dim] += t_delta[dim]; the other axes add +0.0, which leaves them unchanged.
    r.t0 = _mm_add_pd(r.t0, _mm_and_pd(m0, r.d0));
    r.t1 = _mm_add_pd(r.t1, _mm_and_pd(m1, r.d1));
    r.t2 = _mm_add_pd(r.t2, _mm_and_pd(m2, r.d2));
    const __m128i step_idx = _mm_or_si128(_mm_or_si128(_mm_and_si128(_mm_castpd_si128(m0), r.s0),
                                                       _mm_and_si128(_mm_castpd_si128(m1), r.s1)),
                                          _mm_and_si128(_mm_castpd_si128(m2), r.s2));
    r.idx = _mm_add_epi64(r.idx, step_idx);
    __m128i eq = _mm_cmpeq_epi32(r.idx, r.tgt);
    eq = _mm_and_si128(eq, _mm_shuffle_epi32(eq, _MM_SHUFFLE(2, 3, 0, 1)));
    const __m128d dist = _mm_min_pd(_mm_min_pd(r.t0, r.t1), r.t2);
    const __m128d over = _mm_cmpgt_pd(dist, r.len);
    return _mm_movemask_pd(_mm_or_pd(_mm_castsi128_pd(eq), over));
  };

  Regs a = toRegs(spill[0]);
  Regs b = toRegs(spill[1]);
  auto handle = [&](Regs& r, int p, int done) {
    toSpill(r, spill[p]);
    for (int lane = 0; lane < 2; ++lane) {
      if (!alive[p][lane]) continue;
      if ((done >> lane) & 1) {
        LaneRay ray;
        if (next(ray)) {
          load(spill[p], lane, ray);
        } else {
          alive[p][lane] = false;
          kill(spill[p], lane);
          --live;
        }
      } else {
        mark(spill[p].idx[lane]);
      }
    }
    r = toRegs(spill[p]);
  };
  while (live > 0) {
    const int done_a = step(a);
    const int done_b = step(b);
    if ((done_a | done_b) == 0) {
      mark(_mm_cvtsi128_si64(a.idx));
      mark(_mm_cvtsi128_si64(_mm_unpackhi_epi64(a.idx, a.idx)));
      mark(_mm_cvtsi128_si64(b.idx));
      mark(_mm_cvtsi128_si64(_mm_unpackhi_epi64(b.idx, b.idx)));
      continue;
    }
    handle(a, 0, done_a);
    handle(b, 1, done_b);
  }
#else
  // Portable fallback: one ray at a time, the same arithmetic.
  LaneRay r;
  while (next(r)) {
    for (;;) {
      int dim;
      if (r.t_max[0] < r.t_max[1]) {
        dim = r.t_max[0] < r.t_max[2] ? 0 : 2;
      } else {
        dim = r.t_max[1] < r.t_max[2] ? 1 : 2;
      }
      r.t_max[dim] += r.t_delta[dim];
      r.index += r.delta[dim];
      if (r.index == r.target) break;
      if (std::min(std::min(r.t_max[0], r.t_max[1]), r.t_max[2]) > r.length) break;
      mark(r.index);
    }
  }
#endif
}

}  // namespace sonomap::map::detail
