// The pool's faster ways to the large-small contacts, each with the same
// sums as add_large_small_contacts (host/large_contact.h) to the last bit:
//   - a scan of one cell row over the cell-ordered copy (the cpu mode has
//     one), four candidates to a test;
//   - a large particle's neighbour list (LargeParallel's lists): the small
//     particles that were within its reach and a margin when it was built.
#pragma once

#include <algorithm>
#include <bit>
#include <cstdint>
#include <vector>

#include "host/large_contact.h"
#include "scheduler/lane_tests.h"
#include "scheduler/prefetch.h"

namespace hetsim {

// Finds the same touching particles in the same slot order as
// ScanRowOneByOne.
struct ScanRowFourWide {
  const CellOrderedCopy& copy;
  template <class Add>
  void operator()(const SmallGridView& view, unsigned int begin, unsigned int end, hs_float2 xi, float reach,
                  Add&& add) const {
    const LaneProbe probe(xi, reach * reach);
    for (unsigned int first = begin; first < end; first += kTestLanes)
      for (unsigned int lanes = lanes_touching(copy.x.data() + first, copy.y.data() + first, probe) &
                                lanes_below(end, first);
           lanes != 0; lanes &= lanes - 1) {
        const unsigned int s = first + unsigned(std::countr_zero(lanes));
        add(s, hs_float2{copy.x[s], copy.y[s]} - xi, view.velocity[view.cell_particles[s]]);
      }
  }
};

// Large particle i's list: the small particles within its reach plus
// `margin` now, in slot order (the grid's order; a list's order does not
// matter to its sums).
inline void build_large_small_list(std::size_t i, const LargeState& large, const SmallGridView& small,
                                   const PhysicsParams& physics, float margin, std::vector<std::uint32_t>& list) {
  list.clear();
  if (small.position.empty()) return;
  const hs_float2 xi = large.position[i];
  const float reach = large.radius[i] + physics.small_radius + margin;
  const auto scan_row = [&](const SmallGridView& view, unsigned int begin, unsigned int end, hs_float2 centre,
                            float row_reach, auto&&) {
    for (unsigned int s = begin; s < end; ++s) {
      const unsigned int j = view.cell_particles[s];
      if (hs_within(view.position[j] - centre, row_reach * row_reach)) list.push_back(j);
    }
  };
  scan_cells_under(small, cells_under(small.grid, xi, reach), xi, reach, scan_row, 0);
}

// The list's particles lie anywhere in the state's arrays: their positions
// are asked for a large particle ahead of their use. A list is too short to
// be asked for entries ahead within itself: 5.8 entries on average in the
// peer's 1M bed at 0.05 s, 11 in the wave machine at 0.1 s.
inline void prefetch_listed(const SmallGridView& small, const std::vector<std::uint32_t>& list) {
  for (const std::uint32_t j : list) prefetch_line(&small.position[j]);
}

// A touching small particle from a list, with the key of its place in the
// grid path's order: rows bottom to top, cells left to right, each cell in
// id order, that is ascending (cell index, id). Ids are 0..n-1 (a state's
// ids are a permutation of them), so as unsigned they keep their order.
struct ListedSmall {
  std::uint64_t order;
  std::uint32_t j;
  hs_float2 d;
};

// Term 4 from i's list, which must hold every small particle that touches i
// now: its touching entries that the grid path would visit (those in the
// cells under the reach's box, so none outside the grid), added in the grid
// path's order, so the sums and contact rows are add_large_small_contacts'.
template <class OnSmall>
void add_large_small_contacts_listed(hs_disk_sum& sum, std::size_t i, const LargeState& large,
                                     const SmallGridView& small, const PhysicsParams& physics,
                                     const std::vector<std::uint32_t>& list, std::vector<ListedSmall>& touching,
                                     OnSmall&& on_small) {
  if (small.position.empty()) return;
  const hs_float2 xi = large.position[i];
  const float reach = large.radius[i] + physics.small_radius;
  const hs_grid& g = small.grid;
  const CellBox box = cells_under(g, xi, reach);
  touching.clear();
  // A touching particle's velocity, spin and id are asked for as soon as it
  // is found to touch (hints only; the positions: prefetch_listed).
  for (const std::uint32_t j : list) {
    const hs_float2 xj = small.position[j];
    const hs_float2 d = xj - xi;
    if (!hs_touching(d, reach)) continue;
    const int x = hs_cell_coord(xj.x, g.origin_x, g.inv_cell_size, g.nx);
    const int y = hs_cell_coord(xj.y, g.origin_y, g.inv_cell_size, g.ny);
    if (!box.holds(x, y)) continue;  // outside the box, or the grid (-1)
    prefetch_line(&small.velocity[j]);
    prefetch_line(&small.angular_velocity[j]);
    prefetch_line(&small.id[j]);
    const std::uint64_t cell = std::uint64_t(y) * std::uint64_t(g.nx) + std::uint64_t(x);
    touching.push_back({cell << 32 | std::uint32_t(small.id[j]), j, d});
  }
  std::sort(touching.begin(), touching.end(),
            [](const ListedSmall& a, const ListedSmall& b) { return a.order < b.order; });
  for (const ListedSmall& t : touching)
    add_large_small_pair(sum, i, large, small, physics, t.j, t.d, small.velocity[t.j], on_small);
  hs_rows_end(&sum.rows);
}

}  // namespace hetsim
