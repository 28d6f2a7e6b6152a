/* The fluid's passes (cl/fluid.h), one work-item per particle: thin
 * kernels over the shared functions that the host reference calls, so the
 * device gives the host's bits (tests/test_kernels.cpp,
 * tests/test_fluid_device.cpp). The device step (host/cl_fluid_pipeline.h)
 * runs fluid_predict, the grid build of small_pipeline.cl over the
 * predicted positions, the iterations of fluid_lambda and fluid_correct,
 * then fluid_velocity and fluid_finish: the expressions of PbfSolver::step
 * (host/fluid_reference.cpp), in its order. Coupled with large particles,
 * the _coupled passes take their place, and after each correction
 * fluid_large_reaction, after the finish fluid_large_drag gather the
 * reactions, one work-item per large particle. With rigid bodies the
 * _bodies passes take the _coupled ones' place (cl/fluid_bodies.h): the
 * same with the body shapes as boundaries, each work-item adding its
 * particle's reactions to the bodies' fixed-point sums (no order enters
 * them). The sph solver's step
 * (cl/fluid_sph.h) runs the same grid build over the current positions,
 * then sph_density and sph_force: SphSolver::step (host/fluid_sph.cpp). */
#include "cl/platform.h"
#include "cl/types.h"
#include "cl/fluid.h"
#include "cl/fluid_bodies.h"
#include "cl/fluid_sph.h"
#include "cl/integrate.h"

__kernel void fluid_lambda(__global const float2* position, __global const int* cell_of,
                           __global const unsigned int* cell_start, __global const unsigned int* cell_count,
                           __global const unsigned int* cell_particles, __global const hs_wall* walls,
                           __global const float* table, __constant hs_fluid_params* params, __global float* lambda,
                           __global float* relative_density) {
  int i = get_global_id(0);
  hs_fluid_params p = *params;
  if (i >= p.count) return;
  float density;
  lambda[i] = hs_fluid_lambda(i, position, cell_of, cell_start, cell_count, cell_particles, walls, table, p, &density);
  relative_density[i] = density;
}

/* The corrected position, kept inside the walls on the side of `start`. */
__kernel void fluid_correct(__global const float2* position, __global const float2* start,
                            __global const float* lambda, __global const int* cell_of,
                            __global const unsigned int* cell_start, __global const unsigned int* cell_count,
                            __global const unsigned int* cell_particles, __global const hs_wall* walls,
                            __global const float* table, __constant hs_fluid_params* params,
                            __global float2* corrected) {
  int i = get_global_id(0);
  hs_fluid_params p = *params;
  if (i >= p.count) return;
  float2 from_walls;
  float2 moved = position[i] + hs_fluid_correction(i, position, lambda, cell_of, cell_start, cell_count,
                                                   cell_particles, walls, table, p, &from_walls);
  corrected[i] = hs_fluid_keep_inside(moved, start[i], walls, p);
}

__kernel void fluid_xsph(__global const float2* position, __global const float2* velocity,
                         __global const int* cell_of, __global const unsigned int* cell_start,
                         __global const unsigned int* cell_count, __global const unsigned int* cell_particles,
                         __global const hs_wall* walls, __global const float* table,
                         __constant hs_fluid_params* params, __global float2* new_velocity) {
  int i = get_global_id(0);
  hs_fluid_params p = *params;
  if (i >= p.count) return;
  new_velocity[i] = hs_fluid_xsph(i, position, velocity, cell_of, cell_start, cell_count, cell_particles, walls,
                                  table, p);
}

/* The large particles as boundaries (hs_fluid_disks), from their buffers. */
#define HS_DISK_ARGS                                                                                          \
  __global const float2 *large_centre, __global const float *large_radius, __global const float2 *large_velocity, \
      __global const unsigned int *large_start, __global const unsigned int *large_count,                     \
      __global const unsigned int *large_index, __global const float *disk_table
#define HS_DISKS                                                                                       \
  {large_centre, large_radius, large_velocity, large_start, large_count, large_index, disk_table}

__kernel void fluid_lambda_coupled(__global const float2* position, __global const int* cell_of,
                                   __global const unsigned int* cell_start, __global const unsigned int* cell_count,
                                   __global const unsigned int* cell_particles, __global const hs_wall* walls,
                                   __global const float* table, HS_DISK_ARGS, __constant hs_fluid_params* params,
                                   __global float* lambda, __global float* relative_density) {
  int i = get_global_id(0);
  hs_fluid_params p = *params;
  if (i >= p.count) return;
  hs_fluid_disks d = HS_DISKS;
  float density;
  lambda[i] = hs_fluid_lambda_coupled(i, position, cell_of, cell_start, cell_count, cell_particles, walls, table, d,
                                      p, &density);
  relative_density[i] = density;
}

/* The corrected position, and what the reaction gather needs of it. */
__kernel void fluid_correct_coupled(__global const float2* position, __global const float2* start,
                                    __global const float* lambda, __global const int* cell_of,
                                    __global const unsigned int* cell_start, __global const unsigned int* cell_count,
                                    __global const unsigned int* cell_particles, __global const hs_wall* walls,
                                    __global const float* table, HS_DISK_ARGS, __constant hs_fluid_params* params,
                                    __global float2* corrected, __global float* cap, __global float2* moved,
                                    __global int* disk_pushed) {
  int i = get_global_id(0);
  hs_fluid_params p = *params;
  if (i >= p.count) return;
  hs_fluid_disks d = HS_DISKS;
  hs_fluid_coupled_record record;
  corrected[i] = hs_fluid_correct_coupled(i, position, start[i], lambda, cell_of, cell_start, cell_count,
                                          cell_particles, walls, table, d, p, &record);
  cap[i] = record.cap;
  moved[i] = record.moved;
  disk_pushed[i] = record.disk_pushed;
}

/* One work-item per large particle: its reaction sum of this iteration
 * into reaction[l] (the caller offsets the buffer per iteration). */
__kernel void fluid_large_reaction(__global const float2* position, __global const float* lambda,
                                   __global const float* cap, __global const float2* moved,
                                   __global const int* disk_pushed, __global const int* cell_of,
                                   __global const unsigned int* cell_start, __global const unsigned int* cell_count,
                                   __global const unsigned int* cell_particles, HS_DISK_ARGS,
                                   __constant hs_fluid_params* params, int offset, __global float2* reaction) {
  int l = get_global_id(0);
  hs_fluid_params p = *params;
  if (l >= p.large_count) return;
  hs_fluid_disks d = HS_DISKS;
  reaction[offset + l] = hs_fluid_large_reaction(l, position, lambda, cap, moved, disk_pushed, cell_of, cell_start,
                                                 cell_count, cell_particles, d, p);
}

/* One work-item per large particle: the drag of its boundary fluid. */
__kernel void fluid_large_drag(__global const float2* position, __global const float2* velocity,
                               __global const unsigned int* cell_start, __global const unsigned int* cell_count,
                               __global const unsigned int* cell_particles, HS_DISK_ARGS,
                               __constant hs_fluid_params* params, int offset, __global float2* reaction) {
  int l = get_global_id(0);
  hs_fluid_params p = *params;
  if (l >= p.large_count) return;
  hs_fluid_disks d = HS_DISKS;
  reaction[offset + l] = hs_fluid_large_drag(l, position, velocity, cell_start, cell_count, cell_particles, d, p);
}

/* Gravity and the predicted position (PbfSolver::step's first pass). */
__kernel void fluid_predict(__global const float2* position, __global const float2* velocity,
                            __constant hs_fluid_params* params, __global float2* predicted) {
  int i = get_global_id(0);
  hs_fluid_params p = *params;
  if (i >= p.count) return;
  float2 gravity = (float2)(p.gravity_x, p.gravity_y);
  float2 v = velocity[i] + gravity * p.dt;
  predicted[i] = position[i] + v * p.dt;
}

/* The step's velocity before XSPH: (x* - x) / dt. */
__kernel void fluid_velocity(__global const float2* predicted, __global const float2* position,
                             __constant hs_fluid_params* params, __global float2* velocity) {
  int i = get_global_id(0);
  hs_fluid_params p = *params;
  if (i >= p.count) return;
  velocity[i] = (predicted[i] - position[i]) * p.inv_dt;
}

/* The new state of particle i (x, v), the step's failure (lowest hs_failure
 * code, hs_fluid_step_failure with the solver's longest step) and the
 * particles outside the small particles' grid (`outside`: count, lowest id),
 * counted on the positions kept, as the host stepper does. */
void finish_particle(int i, float2 x, float2 v, __global const float2* position, __global const int* ids,
                     float max_move2, __constant hs_small_params* small, __global float2* position_out,
                     __global float2* velocity_out, __global unsigned int* status, __global int* outside) {
  position_out[i] = x;
  velocity_out[i] = v;
  unsigned int failure = hs_fluid_step_failure(x, v, position[i], (unsigned int)ids[i], max_move2);
  if (failure != HS_NO_FAILURE) atomic_min(&status[0], failure);
  if (hs_cell_index(small->grid, x) < 0) {
    atomic_inc(&outside[0]);
    atomic_min(&outside[1], ids[i]);
  }
}

/* XSPH and the new state (finish_particle). */
__kernel void fluid_finish(__global const float2* predicted, __global const float2* velocity,
                           __global const float2* position, __global const int* ids, __global const int* cell_of,
                           __global const unsigned int* cell_start, __global const unsigned int* cell_count,
                           __global const unsigned int* cell_particles, __global const hs_wall* walls,
                           __global const float* table, __constant hs_fluid_params* params,
                           __constant hs_small_params* small, __global float2* position_out,
                           __global float2* velocity_out, __global unsigned int* status, __global int* outside) {
  int i = get_global_id(0);
  hs_fluid_params p = *params;
  if (i >= p.count) return;
  float2 v = hs_fluid_xsph(i, predicted, velocity, cell_of, cell_start, cell_count, cell_particles, walls, table, p);
  finish_particle(i, predicted[i], v, position, ids, p.wall_gap * p.wall_gap, small, position_out, velocity_out,
                  status, outside);
}

/* fluid_finish with the large particles' drag. */
__kernel void fluid_finish_coupled(__global const float2* predicted, __global const float2* velocity,
                                   __global const float2* position, __global const int* ids,
                                   __global const int* cell_of, __global const unsigned int* cell_start,
                                   __global const unsigned int* cell_count,
                                   __global const unsigned int* cell_particles, __global const hs_wall* walls,
                                   __global const float* table, HS_DISK_ARGS, __constant hs_fluid_params* params,
                                   __constant hs_small_params* small, __global float2* position_out,
                                   __global float2* velocity_out, __global unsigned int* status,
                                   __global int* outside) {
  int i = get_global_id(0);
  hs_fluid_params p = *params;
  if (i >= p.count) return;
  hs_fluid_disks d = HS_DISKS;
  float2 v = hs_fluid_xsph(i, predicted, velocity, cell_of, cell_start, cell_count, cell_particles, walls, table, p);
  v += hs_fluid_disks_drag(predicted[i], velocity[i], cell_of[i], d, p);
  finish_particle(i, predicted[i], v, position, ids, p.wall_gap * p.wall_gap, small, position_out, velocity_out,
                  status, outside);
}

/* The rigid bodies' shapes as boundaries (cl/fluid_bodies.h): the shapes,
 * their contact constants (shape_count among them) and the bodies'
 * reaction sums (HS_BODY_SUM_WORDS words per body). */
#define HS_BODY_ARGS \
  __global const hs_body_shape *shapes, __constant hs_body_params *body_params, __global unsigned int *body_sums

/* fluid_lambda_coupled with the body shapes. */
__kernel void fluid_lambda_bodies(__global const float2* position, __global const int* cell_of,
                                  __global const unsigned int* cell_start, __global const unsigned int* cell_count,
                                  __global const unsigned int* cell_particles, __global const hs_wall* walls,
                                  __global const float* table, HS_DISK_ARGS, __global const hs_body_shape* shapes,
                                  __constant hs_body_params* body_params, __constant hs_fluid_params* params,
                                  __global float* lambda, __global float* relative_density) {
  int i = get_global_id(0);
  hs_fluid_params p = *params;
  if (i >= p.count) return;
  hs_fluid_disks d = HS_DISKS;
  float density;
  lambda[i] = hs_fluid_lambda_bodies(i, position, cell_of, cell_start, cell_count, cell_particles, walls, table, d,
                                     shapes, body_params->shape_count, p, &density);
  relative_density[i] = density;
}

/* fluid_correct_coupled with the body shapes; their reactions to body_sums. */
__kernel void fluid_correct_bodies(__global const float2* position, __global const float2* start,
                                   __global const float* lambda, __global const int* cell_of,
                                   __global const unsigned int* cell_start, __global const unsigned int* cell_count,
                                   __global const unsigned int* cell_particles, __global const hs_wall* walls,
                                   __global const float* table, HS_DISK_ARGS, HS_BODY_ARGS,
                                   __constant hs_fluid_params* params, __global float2* corrected,
                                   __global float* cap, __global float2* moved, __global int* disk_pushed) {
  int i = get_global_id(0);
  hs_fluid_params p = *params;
  if (i >= p.count) return;
  hs_fluid_disks d = HS_DISKS;
  hs_body_params bp = *body_params;
  hs_fluid_coupled_record record;
  corrected[i] = hs_fluid_correct_bodies(i, position, start[i], lambda, cell_of, cell_start, cell_count,
                                         cell_particles, walls, table, d, shapes, bp.shape_count, p, bp, body_sums,
                                         &record);
  cap[i] = record.cap;
  moved[i] = record.moved;
  disk_pushed[i] = record.disk_pushed;
}

/* fluid_finish_coupled with the bodies' drag; its reactions to body_sums. */
__kernel void fluid_finish_bodies(__global const float2* predicted, __global const float2* velocity,
                                  __global const float2* position, __global const int* ids,
                                  __global const int* cell_of, __global const unsigned int* cell_start,
                                  __global const unsigned int* cell_count,
                                  __global const unsigned int* cell_particles, __global const hs_wall* walls,
                                  __global const float* table, HS_DISK_ARGS, HS_BODY_ARGS,
                                  __constant hs_fluid_params* params, __constant hs_small_params* small,
                                  __global float2* position_out, __global float2* velocity_out,
                                  __global unsigned int* status, __global int* outside) {
  int i = get_global_id(0);
  hs_fluid_params p = *params;
  if (i >= p.count) return;
  hs_fluid_disks d = HS_DISKS;
  hs_body_params bp = *body_params;
  float2 v = hs_fluid_xsph(i, predicted, velocity, cell_of, cell_start, cell_count, cell_particles, walls, table, p);
  float2 disk_drag = hs_fluid_disks_drag(predicted[i], velocity[i], cell_of[i], d, p);
  v += disk_drag + hs_fluid_shapes_drag(predicted[i], velocity[i], shapes, bp.shape_count, table, d.table, p, bp,
                                        body_sums);
  finish_particle(i, predicted[i], v, position, ids, p.wall_gap * p.wall_gap, small, position_out, velocity_out,
                  status, outside);
}

/* sph: rho_i and rho_near_i (SphSolver::step's density pass). */
__kernel void sph_density(__global const float2* position, __global const int* cell_of,
                          __global const unsigned int* cell_start, __global const unsigned int* cell_count,
                          __global const unsigned int* cell_particles, __global const hs_wall* walls,
                          __global const float* table, __constant hs_fluid_params* params,
                          __constant hs_sph_params* sph, __global float* density, __global float* near_density) {
  int i = get_global_id(0);
  hs_fluid_params p = *params;
  if (i >= p.count) return;
  float near;
  density[i] = hs_sph_density(i, position, cell_of, cell_start, cell_count, cell_particles, walls, table, p, *sph,
                              &near);
  near_density[i] = near;
}

/* sph: the pressure and walls' acceleration, the symplectic Euler step, the
 * step's failure and the particles outside the small particles' grid, as
 * fluid_finish reports them (finish_particle; SphSolver::step's force pass). */
__kernel void sph_force(__global const float2* position, __global const float2* velocity,
                        __global const float* density, __global const float* near_density, __global const int* ids,
                        __global const int* cell_of, __global const unsigned int* cell_start,
                        __global const unsigned int* cell_count, __global const unsigned int* cell_particles,
                        __global const hs_wall* walls, __global const float* table,
                        __constant hs_fluid_params* params, __constant hs_sph_params* sph,
                        __constant hs_small_params* small, __global float2* position_out,
                        __global float2* velocity_out, __global unsigned int* status, __global int* outside) {
  int i = get_global_id(0);
  hs_fluid_params p = *params;
  if (i >= p.count) return;
  float2 wall_part;
  float2 a = hs_sph_pressure_acceleration(i, position, density, near_density, cell_of, cell_start, cell_count,
                                          cell_particles, walls, table, p, *sph, &wall_part);
  float2 x, contact;
  float2 v = hs_sph_advance(i, position, velocity, a, cell_of, cell_start, cell_count, cell_particles, walls, table, p,
                            &x, &contact);
  finish_particle(i, x, v, position, ids, sph->max_move * sph->max_move, small, position_out, velocity_out, status,
                  outside);
}
