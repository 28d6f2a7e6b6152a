/* The gpu mode's large particles: the naive mapping, one work-item per large
 * particle, whose work grows with the particle's radius (large-small) and
 * the number of large particles (large-large over all of them). Kept as the
 * baseline that shows why the hetero mode runs large particles on the CPU.
 *
 * Reactions on small particles are written as entries (small index, force)
 * at per-large offsets from a prefix sum of counts, then merged per small
 * particle in ascending entry order, which is ascending large index: the
 * reference's summation order, without float atomics. */
#include "cl/platform.h"
#include "cl/types.h"
#include "cl/grid.h"
#include "cl/contact.h"
#include "cl/bodies.h"
#include "cl/integrate.h"

/* Number of small particles large particle i touches, or its reactions
 * written from `offset` (when `out_small` is not null) and its force from
 * them added to *force. The shared loop of both passes. */
inline unsigned int large_small_contacts(int i, __global const float2* large_position,
                                         __global const float2* large_velocity,
                                         __global const float* large_radius,
                                         __global const float* damping_small,
                                         __global const float2* small_position,
                                         __global const float2* small_velocity,
                                         __global const unsigned int* cell_start,
                                         __global const unsigned int* cell_count,
                                         __global const unsigned int* cell_particles,
                                         hs_small_params sp, hs_large_params lp,
                                         __global unsigned int* out_small, __global float2* out_force,
                                         unsigned int offset, float2* force) {
  float2 xi = large_position[i];
  float2 vi = large_velocity[i];
  float reach = large_radius[i] + lp.small_radius;
  int x0, x1, y0, y1;
  hs_cell_span(xi.x - reach, xi.x + reach, sp.grid.origin_x, sp.grid.inv_cell_size, sp.grid.nx, &x0, &x1);
  hs_cell_span(xi.y - reach, xi.y + reach, sp.grid.origin_y, sp.grid.inv_cell_size, sp.grid.ny, &y0, &y1);
  unsigned int n = 0;
  if (x1 < x0) return 0u;
  for (int y = y0; y <= y1; ++y) {
    /* A row's cells are consecutive in the cell order: one run of particles. */
    int row = y * sp.grid.nx;
    unsigned int begin = cell_start[row + x0];
    unsigned int end = cell_start[row + x1] + cell_count[row + x1];
    for (unsigned int s = begin; s < end; ++s) {
      unsigned int j = cell_particles[s];
      float2 d = small_position[j] - xi;
      if (!hs_touching(d, reach)) continue;
      if (out_small) {
        float2 fs = hs_contact_force(d, small_velocity[j] - vi, reach, lp.stiffness, damping_small[i], lp.friction,
                                     lp.inv_dt);
        *force += fs;
        out_small[offset + n] = j;
        out_force[offset + n] = fs;
      }
      ++n;
    }
  }
  return n;
}

__kernel void large_small_count(__global const float2* large_position, __global const float2* large_velocity,
                                __global const float* large_radius, __global const float* damping_small,
                                __global const float2* small_position, __global const float2* small_velocity,
                                __global const unsigned int* cell_start, __global const unsigned int* cell_count,
                                __global const unsigned int* cell_particles,
                                __constant hs_small_params* small_params, __constant hs_large_params* large_params,
                                __global unsigned int* counts) {
  int i = get_global_id(0);
  hs_large_params lp = *large_params;
  if (i >= lp.count) return;
  counts[i] = large_small_contacts(i, large_position, large_velocity, large_radius, damping_small, small_position,
                                   small_velocity, cell_start, cell_count, cell_particles, *small_params, lp, 0, 0,
                                   0u, 0);
}

/* Force on large particle i, in the order of every other path: large-large
 * over all large particles ascending, walls, bodies, then large-small. */
__kernel void large_forces(__global const float2* large_position, __global const float2* large_velocity,
                           __global const float* large_radius, __global const float* large_inv_mass,
                           __global const float* damping_small, __global const float* damping_wall,
                           __global const float2* small_position, __global const float2* small_velocity,
                           __global const unsigned int* cell_start, __global const unsigned int* cell_count,
                           __global const unsigned int* cell_particles, __global const hs_wall* walls,
                           __constant hs_small_params* small_params, __constant hs_large_params* large_params,
                           __global const unsigned int* offsets, __global unsigned int* reaction_small,
                           __global float2* reaction_force, __global const hs_body_shape* shapes,
                           __constant hs_body_params* body_params, __global unsigned int* body_sums,
                           __global float2* force) {
  int i = get_global_id(0);
  hs_large_params lp = *large_params;
  if (i >= lp.count) return;
  float2 xi = large_position[i];
  float2 vi = large_velocity[i];
  float ri = large_radius[i];
  float2 f = (float2)(0.0f, 0.0f);
  for (int j = 0; j < lp.count; ++j)
    if (j != i)
      f = hs_add_large_pair_force(f, xi, vi, ri, large_inv_mass[i], large_position[j], large_velocity[j],
                                  large_radius[j], large_inv_mass[j], lp.stiffness, lp.two_zeta_sqrt_k,
                                  lp.damping_offset, lp.friction, lp.inv_dt);
  for (int w = 0; w < lp.wall_count; ++w)
    f += hs_wall_force(walls[w], xi, vi, ri, lp.stiffness, damping_wall[i], lp.friction, lp.inv_dt);
  hs_body_params bp = *body_params;
  if (bp.shape_count > 0) f = hs_add_body_forces(f, xi, vi, ri, large_inv_mass[i], shapes, bp, body_sums);
  if (lp.small_count > 0)
    large_small_contacts(i, large_position, large_velocity, large_radius, damping_small, small_position,
                         small_velocity, cell_start, cell_count, cell_particles, *small_params, lp, reaction_small,
                         reaction_force, offsets[i], &f);
  force[i] = f;
}

/* Arrival rank of each reaction among those of its small particle (the
 * order is restored by grid_sort_cells). */
__kernel void reaction_rank(__global const unsigned int* reaction_small, unsigned int total,
                            __global unsigned int* per_small_count, __global unsigned int* rank) {
  unsigned int e = get_global_id(0);
  if (e >= total) return;
  rank[e] = atomic_inc(&per_small_count[reaction_small[e]]);
}

/* external_force[j] = 0 - f_1 - f_2 - ..., over j's reactions in ascending
 * large index. */
__kernel void merge_reactions(__global const unsigned int* start, __global const unsigned int* count,
                              __global const unsigned int* sorted_reactions, __global const float2* reaction_force,
                              int small_count, __global float2* external_force) {
  int j = get_global_id(0);
  if (j >= small_count) return;
  float2 sum = (float2)(0.0f, 0.0f);
  unsigned int begin = start[j];
  unsigned int end = begin + count[j];
  for (unsigned int s = begin; s < end; ++s) sum -= reaction_force[sorted_reactions[s]];
  external_force[j] = sum;
}

__kernel void integrate_large(__global const float2* position, __global const float2* velocity,
                              __global const float2* force, __global const float* inv_mass,
                              __global const float* radius, __constant hs_large_params* params,
                              __global float2* position_out, __global float2* velocity_out,
                              __global unsigned int* status) {
  int i = get_global_id(0);
  hs_large_params p = *params;
  if (i >= p.count) return;
  float2 x = position[i];
  float2 v = velocity[i];
  int code = hs_integrate(&x, &v, force[i], inv_mass[i], (float2)(p.gravity_x, p.gravity_y), p.dt, radius[i]);
  position_out[i] = x;
  velocity_out[i] = v;
  if (code != HS_STEP_OK) atomic_min(&status[0], hs_failure((unsigned int)i, code));
}
