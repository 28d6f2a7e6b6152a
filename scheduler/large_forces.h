// The pool's faster scan of one cell row for large-small contacts: over the
// cell-ordered copy (the cpu mode has one), four candidates to a test. It
// finds the same touching particles in the same slot order as
// ScanRowOneByOne (host/large_contact.h), so the sums are the same bits.
#pragma once

#include <bit>

#include "host/large_contact.h"
#include "scheduler/lane_tests.h"

namespace hetsim {

struct ScanRowFourWide {
  const CellOrderedCopy& copy;
  template <class Add>
  void operator()(const SmallGridView&, unsigned int begin, unsigned int end, hs_float2 xi, float reach,
                  Add&& add) const {
    const float reach2 = reach * reach;
    for (unsigned int first = begin; first < end; first += kTestLanes)
      for (unsigned int lanes = lanes_within<LaneTest::touching>(copy.x.data() + first, copy.y.data() + first, xi,
                                                                 reach2) &
                                lanes_below(end, first);
           lanes != 0; lanes &= lanes - 1) {
        const unsigned int s = first + unsigned(std::countr_zero(lanes));
        add(s, hs_float2{copy.x[s], copy.y[s]} - xi, hs_float2{copy.vx[s], copy.vy[s]});
      }
  }
};

}  // namespace hetsim
