// The contacts of one large particle, shared by every host path (the
// reference and the oneTBB pool), so they sum the same terms in the same
// order and write the same contact table rows:
//   1. large-large, over `others` in ascending index (touching pairs only);
//   2. walls, in order;
//   3. rigid bodies' shapes, in order (their reactions go to bodies.sums);
//   4. large-small, over the small grid's cells under the bounding box of
//      the reach, row by row, particles ascending within a cell; each
//      touching contact's force on the large particle is added, and its
//      reaction is handed to `on_small`.
#pragma once

#include <algorithm>
#include <span>
#include <utility>

#include "cl/contact.h"
#include "cl/grid.h"
#include "host/physics.h"
#include "host/state.h"

namespace hetsim {

// Read-only views of the small particles and their grid, wherever they live
// (host vectors, or device buffers mapped into host memory).
struct SmallGridView {
  hs_grid grid{};
  std::span<const hs_float2> position, velocity;
  std::span<const float> angular_velocity;
  std::span<const std::int32_t> id;
  std::span<const unsigned int> cell_start, cell_count, cell_particles;
};

inline SmallGridView view_of(const SmallState& small, const CellGrid& cells) {
  return {cells.grid, small.position, small.velocity, small.angular_velocity, small.id, cells.cell_start,
          cells.cell_count, cells.cell_particles};
}

// The particles without their cells, for sums that read no cell (the
// pool's listed large-small contacts), before this step's grid is built.
inline SmallGridView view_without_cells(const SmallState& small, const hs_grid& grid) {
  return {grid, small.position, small.velocity, small.angular_velocity, small.id, {}, {}, {}};
}

// Large particle i's sum, its rows reading `large.contacts` and writing
// `next_contacts` (the next state's table).
inline hs_disk_sum large_sum_begin(std::size_t i, const LargeState& large, std::vector<hs_contact>& next_contacts,
                                   const PhysicsParams& physics) {
  return hs_disk_sum_begin(large.contacts.data(), next_contacts.data(), int(i), physics.contacts_per_large);
}

// Terms 1 to 3 added to `sum`: everything but the small particles, which
// need the grid.
template <class Others>
void add_large_contacts_without_small(hs_disk_sum& sum, std::size_t i, const LargeState& large, const Others& others,
                                      std::span<const hs_wall> walls, const BodyContacts& bodies,
                                      const PhysicsParams& physics) {
  const hs_float2 xi = large.position[i], vi = large.velocity[i];
  const float ri = large.radius[i], wi = large.angular_velocity[i];
  for (const auto j_any : others) {
    const std::size_t j = std::size_t(j_any);
    if (j == i) continue;
    hs_add_large_pair(&sum, xi, vi, ri, wi, physics.large_inv_mass[i], int(j), large.position[j], large.velocity[j],
                      large.radius[j], large.angular_velocity[j], physics.large_inv_mass[j], physics.two_zeta_sqrt_k,
                      physics.damping_offset, physics.law);
  }
  for (std::size_t w = 0; w != walls.size(); ++w)
    hs_add_wall_contact(&sum, int(w), walls[w], xi, vi, ri, wi, physics.damping_large_wall[i], physics.law);
  bodies.add(sum, xi, vi, ri, wi, physics.large_inv_mass[i]);
  hs_rows_end(&sum.rows);
}

// One row's slots [begin, end), in slot order: add(s, d, v) for each small
// particle touching the disk at xi (d its offset, v its velocity). A path may
// scan faster (scheduler/large_forces.h) if it finds the same particles in
// the same order.
struct ScanRowOneByOne {
  template <class Add>
  void operator()(const SmallGridView& small, unsigned int begin, unsigned int end, hs_float2 xi, float reach,
                  Add&& add) const {
    for (unsigned int s = begin; s < end; ++s) {
      const unsigned int j = small.cell_particles[s];
      const hs_float2 d = small.position[j] - xi;
      if (hs_touching(d, reach)) add(s, d, small.velocity[j]);
    }
  }
};

// The small grid's cells under the bounding box of a disk's reach, clipped
// to the grid: columns [x0, x1] of rows [y0, y1] (none when x1 < x0).
struct CellBox {
  int x0, x1, y0, y1;
  bool holds(int x, int y) const { return x >= x0 && x <= x1 && y >= y0 && y <= y1; }
};
inline CellBox cells_under(const hs_grid& g, hs_float2 centre, float reach) {
  CellBox box;
  hs_cell_span(centre.x - reach, centre.x + reach, g.origin_x, g.inv_cell_size, g.nx, &box.x0, &box.x1);
  hs_cell_span(centre.y - reach, centre.y + reach, g.origin_y, g.inv_cell_size, g.ny, &box.y0, &box.y1);
  return box;
}

// scan_row over each row of the box, bottom to top: a row's cells are
// consecutive in the cell order, one run of slots.
template <class ScanRow, class Add>
void scan_cells_under(const SmallGridView& small, const CellBox& box, hs_float2 centre, float reach,
                      const ScanRow& scan_row, Add&& add) {
  if (box.x1 < box.x0) return;  // entirely left or right of the grid
  const std::size_t nx = std::size_t(small.grid.nx);
  for (int y = box.y0; y <= box.y1; ++y) {
    const std::size_t row = std::size_t(y) * nx;
    const unsigned int begin = small.cell_start[row + std::size_t(box.x0)];
    const unsigned int end = small.cell_start[row + std::size_t(box.x1)] + small.cell_count[row + std::size_t(box.x1)];
    scan_row(small, begin, end, centre, reach, add);
  }
}

// Large particle i's contact with small particle j (at offset d from it,
// with velocity vj), added to `sum`; the reaction goes to on_small(j,
// force_on_large, torque_on_small).
template <class OnSmall>
void add_large_small_pair(hs_disk_sum& sum, std::size_t i, const LargeState& large, const SmallGridView& small,
                          const PhysicsParams& physics, unsigned int j, hs_float2 d, hs_float2 vj, OnSmall& on_small) {
  const float rs = physics.small_radius;
  const hs_contact_load load =
      hs_add_disk_contact(&sum, small.id[j], d, vj - large.velocity[i], large.radius[i], rs,
                          large.angular_velocity[i], small.angular_velocity[j], physics.damping_large_small[i],
                          physics.law);
  on_small(j, load.force, rs * load.tangential - load.rolling);
}

// Term 4, added to `sum` (terms 1 to 3): continuing the same sum, so a path
// may compute the two parts at different times and get the same bits. Each
// touching contact's reaction goes to on_small(j, force_on_large,
// torque_on_small).
template <class OnSmall, class ScanRow = ScanRowOneByOne>
void add_large_small_contacts(hs_disk_sum& sum, std::size_t i, const LargeState& large, const SmallGridView& small,
                              const PhysicsParams& physics, OnSmall&& on_small, const ScanRow& scan_row = {}) {
  if (small.position.empty()) return;
  const hs_float2 xi = large.position[i];
  const float reach = large.radius[i] + physics.small_radius;
  scan_cells_under(small, cells_under(small.grid, xi, reach), xi, reach, scan_row,
                   [&](unsigned int s, hs_float2 d, hs_float2 vj) {
                     add_large_small_pair(sum, i, large, small, physics, small.cell_particles[s], d, vj, on_small);
                   });
  hs_rows_end(&sum.rows);
}

}  // namespace hetsim
