// The force on one large particle, shared by every host path (the reference
// and the oneTBB pool), so they sum the same terms in the same order:
//   1. large-large, over `others` in ascending index (touching pairs only);
//   2. walls, in order;
//   3. rigid bodies' shapes, in order (their reactions go to bodies.sums);
//   4. large-small, over the small grid's cells under the bounding box of
//      the reach, row by row, particles ascending within a cell; each
//      touching contact's force on the large particle is added, and its
//      reaction is handed to `on_small(j, force_on_large)`.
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
  std::span<const unsigned int> cell_start, cell_count, cell_particles;
};

inline SmallGridView view_of(const SmallState& small, const CellGrid& cells) {
  return {cells.grid, small.position, small.velocity, cells.cell_start, cells.cell_count,
          cells.cell_particles};
}

// Terms 1 to 3: everything but the small particles, which need the grid.
template <class Others>
hs_float2 large_force_without_small(std::size_t i, const LargeState& large, const Others& others,
                                    std::span<const hs_wall> walls, const BodyContacts& bodies,
                                    const PhysicsParams& physics) {
  const hs_float2 xi = large.position[i], vi = large.velocity[i];
  const float ri = large.radius[i];
  const float k = physics.stiffness, mu = physics.friction, inv_dt = physics.inv_dt;
  hs_float2 f{0.0f, 0.0f};
  for (const auto j_any : others) {
    const std::size_t j = std::size_t(j_any);
    if (j == i) continue;
    f = hs_add_large_pair_force(f, xi, vi, ri, physics.large_inv_mass[i], large.position[j], large.velocity[j],
                                large.radius[j], physics.large_inv_mass[j], k, physics.two_zeta_sqrt_k,
                                physics.damping_offset, mu, inv_dt);
  }
  for (const hs_wall& w : walls) f += hs_wall_force(w, xi, vi, ri, k, physics.damping_large_wall[i], mu, inv_dt);
  return bodies.add(f, xi, vi, ri, physics.large_inv_mass[i]);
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

// Term 4, added to f (terms 1 to 3): continuing the same sum, so a path may
// compute the two parts at different times and get the same bits.
template <class OnSmall, class ScanRow = ScanRowOneByOne>
hs_float2 add_large_small_forces(std::size_t i, hs_float2 f, const LargeState& large, const SmallGridView& small,
                                 const PhysicsParams& physics, OnSmall&& on_small, const ScanRow& scan_row = {}) {
  if (small.position.empty()) return f;
  const hs_float2 xi = large.position[i], vi = large.velocity[i];
  const float ri = large.radius[i];
  const float k = physics.stiffness, mu = physics.friction, inv_dt = physics.inv_dt;
  const hs_grid& g = small.grid;
  const float reach = ri + physics.small_radius;
  int x0, x1, y0, y1;
  hs_cell_span(xi.x - reach, xi.x + reach, g.origin_x, g.inv_cell_size, g.nx, &x0, &x1);
  hs_cell_span(xi.y - reach, xi.y + reach, g.origin_y, g.inv_cell_size, g.ny, &y0, &y1);
  if (x1 < x0) return f;  // entirely left or right of the grid
  const auto add_pair = [&](unsigned int s, hs_float2 d, hs_float2 vj) {
    const hs_float2 fs = hs_contact_force(d, vj - vi, reach, k, physics.damping_large_small[i], mu, inv_dt);
    f += fs;
    on_small(small.cell_particles[s], fs);
  };
  for (int y = y0; y <= y1; ++y) {
    // A row's cells are consecutive in the cell order: one run of particles.
    const std::size_t row = std::size_t(y) * std::size_t(g.nx);
    const unsigned int begin = small.cell_start[row + std::size_t(x0)];
    const unsigned int end = small.cell_start[row + std::size_t(x1)] + small.cell_count[row + std::size_t(x1)];
    scan_row(small, begin, end, xi, reach, add_pair);
  }
  return f;
}

template <class Others, class OnSmall>
hs_float2 large_particle_force(std::size_t i, const LargeState& large, const Others& others,
                               const SmallGridView& small, std::span<const hs_wall> walls,
                               const BodyContacts& bodies, const PhysicsParams& physics, OnSmall&& on_small) {
  return add_large_small_forces(i, large_force_without_small(i, large, others, walls, bodies, physics), large, small,
                                physics, std::forward<OnSmall>(on_small));
}

}  // namespace hetsim
