/* The fluid's force-based solver: weakly compressible SPH in 2D, the
 * formulation of the GPU SPH reference (density and near-density with the
 * spiky kernels, P = k (rho - rho0'), P_near = k_near rho_near, a
 * symmetric pair force), the walls as the half-plane boundary fluid of
 * cl/fluid.h, symplectic Euler. docs/physics.md, "The sph solver", derives
 * the gradients and the step. Every function is a per-particle gather over
 * the 3x3 block of cells in the stored order, as in cl/fluid.h: the same
 * sums on every path (SphSolver::step in host/fluid_sph.cpp, the kernels of
 * cl/fluid_sph.cl). */
#ifndef HS_CL_FLUID_SPH_H
#define HS_CL_FLUID_SPH_H

#include "cl/platform.h"
#include "cl/types.h"
#include "cl/fluid.h"
#include "cl/grid.h"

/* The walls' table of the near density (W_spiky3's half-plane share),
 * after the density's in the same buffer (make_sph_setup). */
HS_FN HS_GLOBAL const float* hs_sph_near_table(HS_GLOBAL const float* table, hs_fluid_params p) {
  return table + 2 * (p.table_size + 1);
}

/* rho_i = sum_j m W_spiky2(r_ij) (self included) + rho0' (the walls' share
 * of W_spiky2), and rho_near_i = sum_j m W_spiky3(r_ij) + rho0' (their
 * share of W_spiky3) in *near. */
HS_FN float hs_sph_density(int i, HS_GLOBAL const hs_float2* position, HS_GLOBAL const int* cell_of,
                           HS_GLOBAL const unsigned int* cell_start, HS_GLOBAL const unsigned int* cell_count,
                           HS_GLOBAL const unsigned int* cell_particles, HS_GLOBAL const hs_wall* walls,
                           HS_GLOBAL const float* table, hs_fluid_params p, hs_sph_params s, float* near) {
  hs_float2 xi = position[i];
  float w2 = 0.0f, w3 = 0.0f;
  /* A particle outside the domain is in no cell, so the gather below never
   * meets it: its own term comes here. Without it its density was 0 and the
   * pressure's 1 / rho^2 made it NaN the step after it left. */
  if (cell_of[i] < 0) {
    w2 = hs_fluid_w2(0.0f, p);
    w3 = hs_fluid_w3(0.0f, p);
  }
  unsigned int begin[3], end[3];
  hs_block_runs(cell_of[i], p.grid, cell_start, cell_count, begin, end);
  for (int k = 0; k < 3; ++k) {
    for (unsigned int c = begin[k]; c < end[k]; ++c) {
      hs_float2 d = xi - position[cell_particles[c]];
      float r2 = d.x * d.x + d.y * d.y;
      if (r2 >= p.h * p.h) continue;
      float r = hs_sqrt(r2);
      w2 += hs_fluid_w2(r, p);
      w3 += hs_fluid_w3(r, p);
    }
  }
  hs_float2 unused;
  float wall_share = hs_fluid_wall_density(xi, walls, table, p, &unused);
  float wall_near = hs_fluid_wall_density(xi, walls, hs_sph_near_table(table, p), p, &unused);
  *near = w3 * p.mass + wall_near * s.rest_density;
  return w2 * p.mass + wall_share * s.rest_density;
}

HS_FN float hs_sph_pressure(float rho, hs_sph_params s) { return s.stiffness * (rho - s.rest_density); }

/* The pressure acceleration of particle i,
 *   a_i = -sum_j m [(P_i + P_j) grad W2_ij + (Pn_i + Pn_j) grad W3_ij] / (2 rho_i rho_j)
 * (the reference's symmetric pair force over rho_i: the term of pair (i, j)
 * is minus that of (j, i) bit for bit, so the pairs conserve momentum), plus
 * the walls': boundary fluid mirroring particle i's pressures (P_b = P_i,
 * Pn_b = Pn_i, rho_b = rho_i) pushes with -(max(P_i, 0) rho0' grad A2 +
 * Pn_i rho0' grad A3) / rho_i^2, A2 and A3 the walls' shares of the two
 * kernels: walls push, they never pull. The walls' part goes to *wall_part. */
HS_FN hs_float2 hs_sph_pressure_acceleration(int i, HS_GLOBAL const hs_float2* position,
                                             HS_GLOBAL const float* density, HS_GLOBAL const float* near_density,
                                             HS_GLOBAL const int* cell_of, HS_GLOBAL const unsigned int* cell_start,
                                             HS_GLOBAL const unsigned int* cell_count,
                                             HS_GLOBAL const unsigned int* cell_particles,
                                             HS_GLOBAL const hs_wall* walls, HS_GLOBAL const float* table,
                                             hs_fluid_params p, hs_sph_params s, hs_float2* wall_part) {
  hs_float2 xi = position[i];
  float rho_i = density[i];
  float pi = hs_sph_pressure(rho_i, s);
  float pn_i = s.near_stiffness * near_density[i];
  hs_float2 sum = hs_make_float2(0.0f, 0.0f);
  unsigned int begin[3], end[3];
  hs_block_runs(cell_of[i], p.grid, cell_start, cell_count, begin, end);
  for (int k = 0; k < 3; ++k) {
    for (unsigned int c = begin[k]; c < end[k]; ++c) {
      int j = (int)cell_particles[c];
      hs_float2 d = xi - position[j];
      float r2 = d.x * d.x + d.y * d.y;
      if (r2 >= p.h * p.h || r2 == 0.0f) continue;
      float r = hs_sqrt(r2);
      float t = 1.0f - r * p.inv_h;
      float rho_j = density[j];
      float pj = hs_sph_pressure(rho_j, s);
      float pn_j = s.near_stiffness * near_density[j];
      /* m dW/dr for both kernels, over 2 rho_i rho_j, along d / r. */
      float coefficient = ((pi + pj) * (s.grad2_scale * t) + (pn_i + pn_j) * (s.grad3_scale * t * t)) /
                          (2.0f * (rho_i * rho_j));
      sum += d * (coefficient / r);
    }
  }
  hs_float2 grad_wall, grad_near;
  hs_fluid_wall_density(xi, walls, table, p, &grad_wall);
  hs_fluid_wall_density(xi, walls, hs_sph_near_table(table, p), p, &grad_near);
  float pushing = pi > 0.0f ? pi : 0.0f;
  float inv_rho2 = 1.0f / (rho_i * rho_i);
  hs_float2 from_walls = (grad_wall * pushing + grad_near * pn_i) * (-s.rest_density * inv_rho2);
  *wall_part = from_walls;
  return sum + from_walls;
}

/* One symplectic Euler step of particle i: v' = v + dt (a_viscosity + a +
 * g), x' = x + dt v'. The viscosity is the reference's mu sum_j (v_j - v_i)
 * W(r_ij), with W_spiky2 weighted m / rho0' and the walls' boundary fluid
 * moving with each wall: hs_fluid_xsph with p.viscosity = mu dt gives
 * v + dt a_viscosity. The new position is kept p.wall_gap inside the walls
 * (hs_fluid_keep_inside: a contact the wall pressure makes rare); a kept
 * particle moves as it was kept, v' = (x' - x) / dt, and the contact's
 * acceleration, (x' - (x + dt v')) / dt^2, goes to *contact (0 when none).
 * `acceleration` is the pressure's (hs_sph_pressure_acceleration). */
HS_FN hs_float2 hs_sph_advance(int i, HS_GLOBAL const hs_float2* position, HS_GLOBAL const hs_float2* velocity,
                               hs_float2 acceleration, HS_GLOBAL const int* cell_of,
                               HS_GLOBAL const unsigned int* cell_start, HS_GLOBAL const unsigned int* cell_count,
                               HS_GLOBAL const unsigned int* cell_particles, HS_GLOBAL const hs_wall* walls,
                               HS_GLOBAL const float* table, hs_fluid_params p, hs_float2* new_position,
                               hs_float2* contact) {
  hs_float2 gravity = hs_make_float2(p.gravity_x, p.gravity_y);
  hs_float2 v = hs_fluid_xsph(i, position, velocity, cell_of, cell_start, cell_count, cell_particles, walls, table, p);
  v += (acceleration + gravity) * p.dt;
  hs_float2 x = position[i];
  hs_float2 free_x = x + v * p.dt;
  hs_float2 kept = hs_fluid_keep_inside(free_x, x, walls, p);
  *contact = hs_make_float2(0.0f, 0.0f);
  if (kept.x != free_x.x || kept.y != free_x.y) {
    *contact = (kept - free_x) * (p.inv_dt * p.inv_dt);
    v = (kept - x) * p.inv_dt;
  }
  *new_position = kept;
  return v;
}

#endif /* HS_CL_FLUID_SPH_H */
