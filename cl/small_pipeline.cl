/* Small-particle pipeline: grid build, small-small and small-wall collision,
 * integration. Kernels are thin: an index guard, then shared code from the
 * cl/ headers, which the host reference calls too. Global sizes are
 * rounded up to the work-group size (no non-uniform work-groups on PoCL), so
 * every kernel guards its index. Parameters come in a __constant buffer:
 * PoCL 3.1 runs kernels that take a struct by value some 25x slower. */
#include "cl/platform.h"
#include "cl/types.h"
#include "cl/grid.h"
#include "cl/gather.h"
#include "cl/neighbours.h"
#include "cl/bodies.h"
#include "cl/integrate.h"

/* Cell of each particle and its arrival rank within the cell. The rank order
 * depends on scheduling; grid_sort_cells restores ascending id order.
 * outside[0] counts particles outside the grid, outside[1] keeps the lowest
 * such id (initialised to INT_MAX by the host). */
__kernel void grid_assign(__global const float2* position, __global const int* ids,
                          __constant hs_small_params* params, __global int* cell_of,
                          __global unsigned int* rank_in_cell, __global unsigned int* cell_count,
                          __global int* outside) {
  int i = get_global_id(0);
  if (i >= params->count) return;
  int cell = hs_cell_index(params->grid, position[i]);
  cell_of[i] = cell;
  if (cell < 0) {
    atomic_inc(&outside[0]);
    atomic_min(&outside[1], ids[i]);
    return;
  }
  rank_in_cell[i] = atomic_inc(&cell_count[cell]);
}

/* Exclusive prefix sum of in[first .. first + n) in chunks: each work-item
 * owns `chunk` consecutive elements, so no local memory or barriers are needed (barriers are slow on
 * PoCL's CPU devices). Pass 1 sums each chunk; the chunk sums are scanned by
 * the next level; pass 2 writes each chunk's running sum from its offset. */
__kernel void scan_chunk_sums(__global const unsigned int* in, __global unsigned int* sums,
                              unsigned int first, unsigned int n, unsigned int chunk) {
  unsigned int g = get_global_id(0);
  if (g * chunk >= n) return;
  unsigned int begin = first + g * chunk;
  unsigned int end = first + min(g * chunk + chunk, n);
  unsigned int total = 0u;
  for (unsigned int k = begin; k < end; ++k) total += in[k];
  sums[g] = total;
}

__kernel void scan_chunk_write(__global const unsigned int* in, __global unsigned int* out,
                               __global const unsigned int* offsets, unsigned int first, unsigned int n,
                               unsigned int chunk) {
  unsigned int g = get_global_id(0);
  if (g * chunk >= n) return;
  unsigned int begin = first + g * chunk;
  unsigned int end = first + min(g * chunk + chunk, n);
  unsigned int running = offsets[g];
  for (unsigned int k = begin; k < end; ++k) {
    unsigned int value = in[k];
    out[k] = running;
    running += value;
  }
}

/* The occupied cells, per chunk of `chunk` particles: cells[2g] is the
 * lowest cell and cells[2g + 1] the highest (INT_MAX and -1 for a chunk with
 * none). The host takes the next step's row window from their rows (one
 * division per chunk there, none per particle here). */
__kernel void grid_rows(__global const int* cell_of, int count, int chunk, __global int* cells) {
  int g = get_global_id(0);
  int begin = g * chunk;
  if (begin >= count) return;
  int end = min(begin + chunk, count);
  int lo = 0x7fffffff, hi = -1;
  for (int i = begin; i < end; ++i) {
    int c = cell_of[i];
    if (c < 0) continue;
    lo = min(lo, c);
    hi = max(hi, c);
  }
  cells[2 * g] = lo;
  cells[2 * g + 1] = hi;
}

__kernel void grid_scatter(__global const int* cell_of, __global const unsigned int* rank_in_cell,
                           __global const unsigned int* cell_start, int count,
                           __global unsigned int* cell_particles) {
  int i = get_global_id(0);
  if (i >= count) return;
  int cell = cell_of[i];
  if (cell >= 0) cell_particles[cell_start[cell] + rank_in_cell[i]] = (unsigned int)i;
}

/* Insertion sort of each cell's particles by id: cells hold a handful of
 * particles, and an order that depends neither on scheduling nor on where
 * particles sit in the arrays (Z-order sorting moves them) makes the
 * collision sums the same on every back end. */
__kernel void grid_sort_cells(__global const unsigned int* cell_start,
                              __global const unsigned int* cell_count, int first_cell, int cell_total,
                              __global const int* ids, __global unsigned int* cell_particles) {
  int c = first_cell + (int)get_global_id(0);
  if (c >= first_cell + cell_total) return;
  unsigned int begin = cell_start[c];
  unsigned int end = begin + cell_count[c];
  for (unsigned int s = begin + 1; s < end; ++s) {
    unsigned int slot = cell_particles[s];
    int key = ids[slot];
    unsigned int t = s;
    while (t > begin && ids[cell_particles[t - 1]] > key) {
      cell_particles[t] = cell_particles[t - 1];
      --t;
    }
    cell_particles[t] = slot;
  }
}

/* Insertion sort of each run of values (the gpu mode's reactions, whose
 * entry order is ascending large index). */
__kernel void sort_runs(__global const unsigned int* start, __global const unsigned int* count, int runs,
                        __global unsigned int* values) {
  int r = get_global_id(0);
  if (r >= runs) return;
  unsigned int begin = start[r];
  unsigned int end = begin + count[r];
  for (unsigned int s = begin + 1; s < end; ++s) {
    unsigned int key = values[s];
    unsigned int t = s;
    while (t > begin && values[t - 1] > key) {
      values[t] = values[t - 1];
      --t;
    }
    values[t] = key;
  }
}

/* A contact table's row ran out of room: the step fails like a blow-up,
 * through the integration's status (reset before the collision). */
inline void report_overflow(const hs_disk_sum* sum, int id, __global unsigned int* status) {
  if (sum->rows.overflow) atomic_min(&status[0], hs_failure((unsigned int)id, HS_STEP_CONTACTS_FULL));
}

__kernel void collide_small(__global const float2* position, __global const float2* velocity,
                            __global const float* angular_velocity, __global const int* ids,
                            __global const int* cell_of, __global const unsigned int* cell_start,
                            __global const unsigned int* cell_count,
                            __global const unsigned int* cell_particles,
                            __global const hs_wall* walls, __constant hs_small_params* params,
                            __global const hs_contact* contacts, __global hs_contact* contacts_out,
                            __global float2* force, __global float* torque, __global unsigned int* status) {
  int i = get_global_id(0);
  hs_small_params p = *params;
  if (i >= p.count) return;
  hs_disk_sum sum = hs_small_force(i, position, velocity, angular_velocity, ids, cell_of, cell_start, cell_count,
                                   cell_particles, walls, p, contacts, contacts_out);
  force[i] = sum.force;
  torque[i] = sum.torque;
  report_overflow(&sum, ids[i], status);
}

/* The neighbour lists (cl/neighbours.h), from this step's grid. */
__kernel void build_small_lists(__global const float2* position, __global const int* cell_of,
                                __global const unsigned int* cell_start, __global const unsigned int* cell_count,
                                __global const unsigned int* cell_particles, __constant hs_small_params* params,
                                __global unsigned int* list, __global unsigned int* list_count,
                                __global float2* origin) {
  int i = get_global_id(0);
  hs_small_params p = *params;
  if (i >= p.count) return;
  hs_build_small_list(i, position, cell_of, cell_start, cell_count, cell_particles, p, list, list_count, origin);
}

/* collide_small from the neighbour lists: the same results. */
__kernel void collide_small_listed(__global const float2* position, __global const float2* velocity,
                                   __global const float* angular_velocity, __global const int* ids,
                                   __global const int* cell_of, __global const unsigned int* cell_start,
                                   __global const unsigned int* cell_count,
                                   __global const unsigned int* cell_particles, __global const hs_wall* walls,
                                   __constant hs_small_params* params, __global const unsigned int* list,
                                   __global const unsigned int* list_count, __global const hs_contact* contacts,
                                   __global hs_contact* contacts_out, __global float2* force, __global float* torque,
                                   __global unsigned int* status) {
  int i = get_global_id(0);
  hs_small_params p = *params;
  if (i >= p.count) return;
  hs_disk_sum sum = hs_small_force_listed(i, position, velocity, angular_velocity, ids, cell_of, cell_start,
                                          cell_count, cell_particles, walls, p, list, list_count, contacts,
                                          contacts_out);
  force[i] = sum.force;
  torque[i] = sum.torque;
  report_overflow(&sum, ids[i], status);
}

/* outgrown[0] becomes nonzero when some particle has moved too far from
 * where the lists were built (every writer writes the same value). */
__kernel void mark_outgrown_lists(__global const float2* position, __global const float2* origin,
                                  __constant hs_small_params* params, __global unsigned int* outgrown) {
  int i = get_global_id(0);
  hs_small_params p = *params;
  if (i >= p.count) return;
  if (hs_list_outgrown(position[i], origin[i], p.list_drift2)) outgrown[0] = 1u;
}

/* Adds the rigid bodies' contacts after collide_small, only for the small
 * particles in the cells under the shapes: HS_RUN_LANES work-items per run
 * of cells, each taking every HS_RUN_LANES-th particle of the run. Each
 * particle's row continues where collide_small ended it. */
__kernel void collide_bodies_small(__global const float2* position, __global const float2* velocity,
                                   __global const float* angular_velocity, __global const int* ids,
                                   __global const unsigned int* cell_start, __global const unsigned int* cell_count,
                                   __global const unsigned int* cell_particles, __global const hs_cell_run* runs,
                                   int run_count, __constant hs_small_params* params,
                                   __global const hs_body_shape* shapes, __constant hs_body_params* body_params,
                                   __global unsigned int* body_sums, __global const hs_contact* contacts,
                                   __global hs_contact* contacts_out, __global float2* force,
                                   __global float* torque, __global unsigned int* status) {
  int r = get_global_id(0) / HS_RUN_LANES;
  int lane = get_global_id(0) % HS_RUN_LANES;
  if (r >= run_count) return;
  hs_small_params p = *params;
  hs_body_params bp = *body_params;
  hs_cell_run run = runs[r];
  int row = run.row * p.grid.nx;
  unsigned int begin = cell_start[row + run.first];
  unsigned int end = cell_start[row + run.last] + cell_count[row + run.last];
  for (unsigned int s = begin + (unsigned int)lane; s < end; s += HS_RUN_LANES) {
    unsigned int j = cell_particles[s];
    hs_disk_sum sum;
    sum.force = force[j];
    sum.torque = torque[j];
    sum.rows = hs_rows_resume(contacts, contacts_out, (int)j, HS_SMALL_CONTACTS);
    hs_add_body_contacts(&sum, position[j], velocity[j], p.radius, angular_velocity[j], p.inv_mass, shapes, bp,
                         body_sums);
    hs_rows_end(&sum.rows);
    force[j] = sum.force;
    torque[j] = sum.torque;
    report_overflow(&sum, ids[j], status);
  }
}

/* Symplectic Euler with the external (large-small) force and torque added,
 * translation then rotation. Writes to separate
 * output arrays so the last good state survives a blow-up. status[0] keeps
 * min(hs_failure(id, code)) over failing particles: the lowest failing id
 * and its reason, whatever the scheduling or the array order; a particle
 * reports the translation's code, else the rotation's. */
__kernel void integrate_small(__global const float2* position, __global const float2* velocity,
                              __global const float* angle, __global const float* angular_velocity,
                              __global const float2* force, __global const float* torque,
                              __global const float2* external_force, __global const float* external_torque,
                              __global const int* ids, __constant hs_small_params* params,
                              __global float2* position_out, __global float2* velocity_out,
                              __global float* angle_out, __global float* angular_velocity_out,
                              __global unsigned int* status) {
  int i = get_global_id(0);
  hs_small_params p = *params;
  if (i >= p.count) return;
  float2 x = position[i];
  float2 v = velocity[i];
  float a = angle[i];
  float w = angular_velocity[i];
  int code = hs_integrate(&x, &v, force[i] + external_force[i], p.inv_mass,
                          (float2)(p.gravity_x, p.gravity_y), p.dt, p.radius);
  int spin = hs_integrate_rotation(&a, &w, torque[i] + external_torque[i], p.inv_inertia, p.dt);
  if (code == HS_STEP_OK) code = spin;
  position_out[i] = x;
  velocity_out[i] = v;
  angle_out[i] = a;
  angular_velocity_out[i] = w;
  if (code != HS_STEP_OK) atomic_min(&status[0], hs_failure((unsigned int)ids[i], code));
}

/* Applies a new particle order (Z-order sorting): slot k takes the particle
 * of slot order[k]. Written to the spare arrays, which then become current.
 * The fluid's pipeline shares it; its particles do not rotate. */
__kernel void permute_small(__global const unsigned int* order, __global const float2* position,
                            __global const float2* velocity, __global const int* ids, int count,
                            __global float2* position_out, __global float2* velocity_out, __global int* ids_out) {
  int k = get_global_id(0);
  if (k >= count) return;
  unsigned int from = order[k];
  position_out[k] = position[from];
  velocity_out[k] = velocity[from];
  ids_out[k] = ids[from];
}

/* The same order for the rotation: angles, spins and contact rows
 * (HS_SMALL_CONTACTS entries per slot, keyed by ids, so a row follows its
 * particle unchanged). */
__kernel void permute_small_rotation(__global const unsigned int* order, __global const float* angle,
                                     __global const float* angular_velocity, __global const hs_contact* contacts,
                                     int count, __global float* angle_out, __global float* angular_velocity_out,
                                     __global hs_contact* contacts_out) {
  int k = get_global_id(0);
  if (k >= count) return;
  unsigned int from = order[k];
  angle_out[k] = angle[from];
  angular_velocity_out[k] = angular_velocity[from];
  for (int c = 0; c < HS_SMALL_CONTACTS; ++c)
    contacts_out[k * HS_SMALL_CONTACTS + c] = contacts[from * HS_SMALL_CONTACTS + c];
}
