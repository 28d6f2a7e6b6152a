/* Small-particle pipeline: grid build, small-small and small-wall collision,
 * integration. Kernels are thin: an index guard, then shared code from
 * hetsim_shared.h, which the host reference calls too. Global sizes are
 * rounded up to the work-group size (no non-uniform work-groups on PoCL), so
 * every kernel guards its index. */
#include "hetsim_shared.h"

/* Cell of each particle and its arrival rank within the cell. The rank order
 * depends on scheduling; grid_sort_cells restores ascending index order.
 * outside[0] counts particles outside the grid, outside[1] keeps the lowest
 * such index (initialised to INT_MAX by the host). */
__kernel void grid_assign(__global const float2* position, int count, hs_grid grid,
                          __global int* cell_of, __global unsigned int* rank_in_cell,
                          __global unsigned int* cell_count, __global int* outside) {
  int i = get_global_id(0);
  if (i >= count) return;
  int cell = hs_cell_index(grid, position[i]);
  cell_of[i] = cell;
  if (cell < 0) {
    atomic_inc(&outside[0]);
    atomic_min(&outside[1], i);
    return;
  }
  rank_in_cell[i] = atomic_inc(&cell_count[cell]);
}

/* Exclusive prefix sum of one work-group's slice (Hillis-Steele in local
 * memory); the slice total goes to block_sums. */
__kernel void scan_block(__global const unsigned int* in, __global unsigned int* out,
                         __global unsigned int* block_sums, unsigned int n,
                         __local unsigned int* scratch) {
  unsigned int lid = get_local_id(0);
  unsigned int size = get_local_size(0);
  unsigned int gid = get_global_id(0);
  unsigned int value = gid < n ? in[gid] : 0u;
  __local unsigned int* src = scratch;
  __local unsigned int* dst = scratch + size;
  src[lid] = value;
  barrier(CLK_LOCAL_MEM_FENCE);
  for (unsigned int offset = 1; offset < size; offset <<= 1) {
    dst[lid] = lid >= offset ? src[lid] + src[lid - offset] : src[lid];
    barrier(CLK_LOCAL_MEM_FENCE);
    __local unsigned int* t = src;
    src = dst;
    dst = t;
  }
  if (gid < n) out[gid] = src[lid] - value; /* inclusive -> exclusive */
  if (lid == size - 1) block_sums[get_group_id(0)] = src[lid];
}

/* Adds the scanned total of all earlier slices to each element. */
__kernel void scan_add_offsets(__global unsigned int* data, __global const unsigned int* offsets,
                               unsigned int n) {
  unsigned int gid = get_global_id(0);
  if (gid >= n) return;
  data[gid] += offsets[get_group_id(0)];
}

__kernel void grid_scatter(__global const int* cell_of, __global const unsigned int* rank_in_cell,
                           __global const unsigned int* cell_start, int count,
                           __global unsigned int* cell_particles) {
  int i = get_global_id(0);
  if (i >= count) return;
  int cell = cell_of[i];
  if (cell >= 0) cell_particles[cell_start[cell] + rank_in_cell[i]] = (unsigned int)i;
}

/* Insertion sort of each cell's particle indices: cells hold a handful of
 * particles, and a fixed order makes the collision sums deterministic. */
__kernel void grid_sort_cells(__global const unsigned int* cell_start,
                              __global const unsigned int* cell_count, int cell_total,
                              __global unsigned int* cell_particles) {
  int c = get_global_id(0);
  if (c >= cell_total) return;
  unsigned int begin = cell_start[c];
  unsigned int end = begin + cell_count[c];
  for (unsigned int s = begin + 1; s < end; ++s) {
    unsigned int key = cell_particles[s];
    unsigned int t = s;
    while (t > begin && cell_particles[t - 1] > key) {
      cell_particles[t] = cell_particles[t - 1];
      --t;
    }
    cell_particles[t] = key;
  }
}

__kernel void collide_small(__global const float2* position, __global const float2* velocity,
                            __global const int* cell_of, __global const unsigned int* cell_start,
                            __global const unsigned int* cell_count,
                            __global const unsigned int* cell_particles,
                            __global const hs_wall* walls, hs_small_params params,
                            __global float2* force) {
  int i = get_global_id(0);
  if (i >= params.count) return;
  force[i] = hs_small_force(i, position, velocity, cell_of, cell_start, cell_count,
                            cell_particles, walls, params);
}

/* Symplectic Euler with the external (large-small) force added. Writes to
 * separate output arrays so the last good state survives a blow-up.
 * status[0] keeps min(index * 4 + code) over failing particles: the lowest
 * failing index and its reason, whatever the scheduling. */
__kernel void integrate_small(__global const float2* position, __global const float2* velocity,
                              __global const float2* force, __global const float2* external_force,
                              hs_small_params params, __global float2* position_out,
                              __global float2* velocity_out, __global unsigned int* status) {
  int i = get_global_id(0);
  if (i >= params.count) return;
  float2 x = position[i];
  float2 v = velocity[i];
  int code = hs_integrate(&x, &v, force[i] + external_force[i], params.inv_mass,
                          (float2)(params.gravity_x, params.gravity_y), params.dt, params.radius);
  position_out[i] = x;
  velocity_out[i] = v;
  if (code != HS_STEP_OK) atomic_min(&status[0], (unsigned int)i * 4u + (unsigned int)code);
}
