// Four-wide contact tests over particles stored as separate coordinates
// (CellOrderedCopy), for the host gathers. Each computes dist2 with the same
// float operations, in the same order, as the shared contact functions, so a
// candidate left out is one for which they would return exactly zero.
#pragma once

#include "cl/hetsim_shared.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace hetsim {

inline constexpr unsigned int kTestLanes = 4;  // candidates tested at once

// The lanes of the four-wide batch at `first` that lie below `count`.
inline unsigned int lanes_below(std::size_t count, std::size_t first) {
  return count - first < kTestLanes ? (1u << (count - first)) - 1u : (1u << kTestLanes) - 1u;
}

// Bit k set where candidate k at (x[k], y[k]) may touch a disk at p:
//   kind = may_touch: not (dist2 >= reach2) and dist2 != 0, the negation of
//          hs_contact_force's early return (NaN included);
//   kind = touching:  hs_touching (NaN excluded).
enum class LaneTest { may_touch, touching };

template <LaneTest kind>
inline unsigned int lanes_within(const float* x, const float* y, hs_float2 p, float reach2) {
#if defined(__SSE2__)
  const __m128 dx = _mm_sub_ps(_mm_loadu_ps(x), _mm_set1_ps(p.x));
  const __m128 dy = _mm_sub_ps(_mm_loadu_ps(y), _mm_set1_ps(p.y));
  const __m128 dist2 = _mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy));
  const __m128 near = kind == LaneTest::may_touch ? _mm_cmpnge_ps(dist2, _mm_set1_ps(reach2))
                                                  : _mm_cmplt_ps(dist2, _mm_set1_ps(reach2));
  return unsigned(_mm_movemask_ps(_mm_and_ps(near, _mm_cmpneq_ps(dist2, _mm_setzero_ps()))));
#else
  unsigned int mask = 0;
  for (unsigned int k = 0; k < kTestLanes; ++k) {
    const float dx = x[k] - p.x, dy = y[k] - p.y;
    const float dist2 = dx * dx + dy * dy;
    const bool near = kind == LaneTest::may_touch ? !(dist2 >= reach2) : dist2 < reach2;
    if (near && dist2 != 0.0f) mask |= 1u << k;
  }
  return mask;
#endif
}

}  // namespace hetsim
