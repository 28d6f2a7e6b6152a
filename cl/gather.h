/* Small particles: the per-particle gather over the grid and the walls. */
#ifndef HS_CL_GATHER_H
#define HS_CL_GATHER_H

#include "cl/platform.h"
#include "cl/types.h"
#include "cl/contact.h"
#include "cl/grid.h"

/* A small particle's contacts with every wall, in order. */
HS_FN void hs_add_small_wall_contacts(hs_disk_sum* sum, HS_GLOBAL const hs_wall* walls, hs_small_params p, hs_float2 x,
                                      hs_float2 v, float omega) {
  for (int w = 0; w < p.wall_count; ++w)
    hs_add_wall_contact(sum, w, walls[w], x, v, p.radius, omega, p.damping_wall, p.law);
}

/* The contacts of small particle i with the small particles in its 3x3
 * block of cells, visited row by row and, within a cell, in the cell's
 * stored order (ascending particle id on every back end), then with every
 * wall in order (hs_block_runs: one contiguous run of slots per row). Each
 * particle sums only its own force and torque and writes only its own row of
 * the contact table (new_table; its history comes from old_table): no
 * atomics, and the summation order is fixed, so the result does not depend
 * on scheduling. The row is ended; hs_rows_resume continues it. */
HS_FN hs_disk_sum hs_small_force(int i, HS_GLOBAL const hs_float2* position, HS_GLOBAL const hs_float2* velocity,
                                 HS_GLOBAL const float* angular_velocity, HS_GLOBAL const int* ids,
                                 HS_GLOBAL const int* cell_of, HS_GLOBAL const unsigned int* cell_start,
                                 HS_GLOBAL const unsigned int* cell_count,
                                 HS_GLOBAL const unsigned int* cell_particles, HS_GLOBAL const hs_wall* walls,
                                 hs_small_params p, HS_GLOBAL const hs_contact* old_table,
                                 HS_GLOBAL hs_contact* new_table) {
  hs_float2 xi = position[i];
  hs_float2 vi = velocity[i];
  float wi = angular_velocity[i];
  hs_disk_sum sum = hs_disk_sum_begin(old_table, new_table, i, HS_SMALL_CONTACTS);
  float reach = p.radius + p.radius;
  unsigned int begin[3], end[3];
  hs_block_runs(cell_of[i], p.grid, cell_start, cell_count, begin, end);
  for (int k = 0; k < 3; ++k) {
    for (unsigned int s = begin[k]; s < end[k]; ++s) {
      int j = (int)cell_particles[s];
      if (j == i) continue;
      hs_float2 d = position[j] - xi;
      if (!hs_touching(d, reach)) continue;
      hs_add_disk_contact(&sum, ids[j], d, velocity[j] - vi, p.radius, p.radius, wi, angular_velocity[j],
                          p.damping_pair, p.law);
    }
  }
  hs_add_small_wall_contacts(&sum, walls, p, xi, vi, wi);
  hs_rows_end(&sum.rows);
  return sum;
}

#endif /* HS_CL_GATHER_H */
