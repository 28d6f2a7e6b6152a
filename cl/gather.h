/* Small particles: the per-particle gather over the grid and the walls. */
#ifndef HS_CL_GATHER_H
#define HS_CL_GATHER_H

#include "cl/platform.h"
#include "cl/types.h"
#include "cl/contact.h"
#include "cl/grid.h"

/* Force on small particle i from the small particles in its 3x3 block of
 * cells, visited row by row and, within a cell, in the cell's stored order
 * (ascending particle index on every back end), then from every wall in
 * order (hs_block_runs: one contiguous run of slots per row). Each particle
 * sums only its own force: no atomics, and the summation order is fixed, so
 * the result does not depend on scheduling. */
HS_FN hs_float2 hs_small_force(int i, HS_GLOBAL const hs_float2* position,
                               HS_GLOBAL const hs_float2* velocity, HS_GLOBAL const int* cell_of,
                               HS_GLOBAL const unsigned int* cell_start, HS_GLOBAL const unsigned int* cell_count,
                               HS_GLOBAL const unsigned int* cell_particles, HS_GLOBAL const hs_wall* walls,
                               hs_small_params p) {
  hs_float2 xi = position[i];
  hs_float2 vi = velocity[i];
  hs_float2 force = hs_make_float2(0.0f, 0.0f);
  float reach = p.radius + p.radius;
  unsigned int begin[3], end[3];
  hs_block_runs(cell_of[i], p.grid, cell_start, cell_count, begin, end);
  for (int k = 0; k < 3; ++k) {
    for (unsigned int s = begin[k]; s < end[k]; ++s) {
      int j = (int)cell_particles[s];
      if (j == i) continue;
      force += hs_contact_force(position[j] - xi, velocity[j] - vi, reach, p.stiffness, p.damping_pair,
                                p.friction, p.inv_dt);
    }
  }
  for (int w = 0; w < p.wall_count; ++w) {
    force += hs_wall_force(walls[w], xi, vi, p.radius, p.stiffness, p.damping_wall, p.friction,
                           p.inv_dt);
  }
  return force;
}

#endif /* HS_CL_GATHER_H */
