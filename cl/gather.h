/* Small particles: the per-particle gather over the grid and the walls. */
#ifndef HS_CL_GATHER_H
#define HS_CL_GATHER_H

#include "cl/platform.h"
#include "cl/types.h"
#include "cl/contact.h"

/* Force on small particle i from the small particles in its 3x3 block of
 * cells, visited row by row and, within a cell, in the cell's stored order
 * (ascending particle index on every back end), then from every wall in
 * order. The three cells of a row are consecutive in the cell order, so
 * their particles form one contiguous run of cell_particles. Each particle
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
  int cell = cell_of[i];
  if (cell >= 0) {
    int cx = cell % p.grid.nx;
    int cy = cell / p.grid.nx;
    int x0 = cx > 0 ? cx - 1 : 0;
    int x1 = cx + 1 < p.grid.nx ? cx + 1 : p.grid.nx - 1;
    for (int y = cy - 1; y <= cy + 1; ++y) {
      if (y < 0 || y >= p.grid.ny) continue;
      int row = y * p.grid.nx;
      unsigned int begin = cell_start[row + x0];
      unsigned int end = cell_start[row + x1] + cell_count[row + x1];
      for (unsigned int s = begin; s < end; ++s) {
        int j = (int)cell_particles[s];
        if (j == i) continue;
        force += hs_contact_force(position[j] - xi, velocity[j] - vi, reach, p.stiffness, p.damping_pair,
                                  p.friction, p.inv_dt);
      }
    }
  }
  for (int w = 0; w < p.wall_count; ++w) {
    force += hs_wall_force(walls[w], xi, vi, p.radius, p.stiffness, p.damping_wall, p.friction,
                           p.inv_dt);
  }
  return force;
}

#endif /* HS_CL_GATHER_H */
