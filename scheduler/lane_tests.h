// Four-wide contact tests over particles stored as separate coordinates
// (CellOrderedCopy), for the host gathers. Each computes dist2 with the same
// float operations, in the same order, as the shared contact functions, so a
// candidate left out is one for which they would return exactly zero.
#pragma once

#include "cl/hetsim_shared.h"

#include <algorithm>
#include <cstddef>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace hetsim {

inline constexpr unsigned int kTestLanes = 4;  // candidates tested at once

// The lowest n lanes, n <= kTestLanes; from a table: a shift by a count in
// a register costs the x86 three moves.
inline unsigned int lowest_lanes(std::size_t n) {
  static constexpr unsigned int kLanes[kTestLanes + 1] = {0x0, 0x1, 0x3, 0x7, 0xf};
  return kLanes[n];
}

// The lanes of the four-wide batch at `first` that lie below `count`.
inline unsigned int lanes_below(std::size_t count, std::size_t first) {
  return lowest_lanes(std::min<std::size_t>(count - first, kTestLanes));
}

// A disk's centre and the square of its reach, spread over the lanes once
// for the many tests of one particle's candidates.
struct LaneProbe {
#if defined(__SSE2__)
  __m128 x, y, reach2;
  LaneProbe(hs_float2 p, float r2) : x(_mm_set1_ps(p.x)), y(_mm_set1_ps(p.y)), reach2(_mm_set1_ps(r2)) {}
#else
  hs_float2 p;
  float reach2;
  LaneProbe(hs_float2 centre, float r2) : p(centre), reach2(r2) {}
#endif
};

// Bit k set where candidate k at (x[k], y[k]) touches the probe's disk:
// hs_touching on d = candidate - centre (NaN excluded, and a candidate on
// the centre itself, the particle included, left out).
inline unsigned int lanes_touching(const float* x, const float* y, const LaneProbe& probe) {
#if defined(__SSE2__)
  const __m128 dx = _mm_sub_ps(_mm_loadu_ps(x), probe.x);
  const __m128 dy = _mm_sub_ps(_mm_loadu_ps(y), probe.y);
  const __m128 dist2 = _mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy));
  const __m128 near = _mm_cmplt_ps(dist2, probe.reach2);
  return unsigned(_mm_movemask_ps(_mm_and_ps(near, _mm_cmpneq_ps(dist2, _mm_setzero_ps()))));
#else
  unsigned int mask = 0;
  for (unsigned int k = 0; k < kTestLanes; ++k) {
    const float dx = x[k] - probe.p.x, dy = y[k] - probe.p.y;
    const float dist2 = dx * dx + dy * dy;
    if (dist2 < probe.reach2 && dist2 != 0.0f) mask |= 1u << k;
  }
  return mask;
#endif
}

}  // namespace hetsim
