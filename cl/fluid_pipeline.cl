/* The fluid's passes (cl/fluid.h), one work-item per particle: thin
 * kernels over the shared functions that the host reference calls, so the
 * device gives the host's bits (tests/test_kernels.cpp). Not yet driven by
 * a device step: the gpu and hetero modes refuse fluid scenes for now. */
#include "cl/platform.h"
#include "cl/types.h"
#include "cl/fluid.h"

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
