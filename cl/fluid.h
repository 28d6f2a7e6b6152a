/* The fluid material of the small particles: position-based fluids
 * (Macklin & Mueller 2013) in 2D, with the spiky kernels of the GPU SPH
 * reference and a wall density term (a half-plane of boundary fluid behind
 * every wall, as in Akinci et al. 2012's boundary handling). docs/physics.md,
 * "The fluid", derives the normalisations. Every function here is a
 * per-particle gather over the 3x3 block of cells of a grid whose cells are
 * at least h wide, visiting cells row by row and, within a cell, the stored
 * order (ascending id on every back end): the same sums on every path. The
 * coupling with large particles gathers the same way: a fluid particle over
 * the 3x3 block of the large particles' grid, a large particle over the
 * fluid grid's cells within its reach (docs/physics.md, "Coupling with
 * large particles"). */
#ifndef HS_CL_FLUID_H
#define HS_CL_FLUID_H

#include "cl/platform.h"
#include "cl/types.h"
#include "cl/contact.h"
#include "cl/grid.h"
#include "cl/integrate.h"

/* W_spiky2(r) = 6/(pi h^2) (1 - r/h)^2 and W_spiky3(r) = 10/(pi h^2) (1 - r/h)^3
 * for r < h, 0 beyond; each integrates to 1 over the plane. */
HS_FN float hs_fluid_w2(float r, hs_fluid_params p) {
  float t = 1.0f - r * p.inv_h;
  return t > 0.0f ? p.w2_norm * t * t : 0.0f;
}
HS_FN float hs_fluid_w3(float r, hs_fluid_params p) {
  float t = 1.0f - r * p.inv_h;
  return t > 0.0f ? p.w3_norm * t * t * t : 0.0f;
}

/* (m / rho0') grad_i W_spiky2(|d|), d = x_i - x_j, 0 < |d| = r < h: the
 * gradient of particle j's share of C_i with respect to x_i (rho0' is the
 * rest lattice's kernel sum, see hs_fluid_params). Swapping i and j
 * negates d exactly, hence the result: pair corrections conserve momentum. */
HS_FN hs_float2 hs_fluid_grad(hs_float2 d, float r, hs_fluid_params p) {
  float t = 1.0f - r * p.inv_h;
  return d * (-(p.grad_scale * t) / r);
}

/* A(q) and dA/dq (in *slope) at distance s = q h from a wall, by linear
 * interpolation in the table (below); 0 from h on. */
HS_FN float hs_fluid_wall_share(float s, HS_GLOBAL const float* table, hs_fluid_params p, float* slope) {
  float f = s * p.inv_h * (float)p.table_size;
  int k = (int)f;
  if (!(f >= 0.0f) || k >= p.table_size) {
    *slope = 0.0f;
    return 0.0f;
  }
  float frac = f - (float)k;
  *slope = table[2 * k + 1] + (table[2 * k + 3] - table[2 * k + 1]) * frac;
  return table[2 * k] + (table[2 * k + 2] - table[2 * k]) * frac;
}

/* The boundary: the share A(q) of the kernel that a half-plane at distance
 * q h covers, and dA/dq, tabulated at q = k / table_size (k = 0..table_size,
 * pairs A, dA/dq), already scaled as a lattice of particles would fill it.
 * Returns the walls' share of C_i (sum over walls of A) and their gradient
 * with respect to x_i in *grad. */
HS_FN float hs_fluid_wall_density(hs_float2 x, HS_GLOBAL const hs_wall* walls, HS_GLOBAL const float* table,
                                  hs_fluid_params p, hs_float2* grad) {
  float share = 0.0f;
  hs_float2 g = hs_make_float2(0.0f, 0.0f);
  for (int w = 0; w < p.wall_count; ++w) {
    hs_float2 d = x - hs_wall_closest_point(walls[w], x);
    float s2 = d.x * d.x + d.y * d.y;
    if (s2 >= p.h * p.h || s2 == 0.0f) continue;
    float s = hs_sqrt(s2);
    float da;
    share += hs_fluid_wall_share(s, table, p, &da);
    g += d * (da * p.inv_h / s);
  }
  *grad = g;
  return share;
}

/* The large particles as boundaries of the fluid: the share A(q, t) of the
 * kernel that a solid disk of radius R covers at distance s = q h from its
 * surface, t = h / (R + h) (t = 0: the half-plane; the disk table's rows
 * t = j / HS_FLUID_DISK_ROWS, j = 0..HS_FLUID_DISK_ROWS, each as the wall
 * table: table_size + 1 pairs A, dA/dq at q = k / table_size, scaled as a
 * lattice would fill the disk). Bilinear in q and t; *slope is dA/dq. */
#define HS_FLUID_DISK_ROWS 16
HS_FN float hs_fluid_disk_table_share(float s, float radius, HS_GLOBAL const float* disk_table, hs_fluid_params p,
                                      float* slope) {
  float t = p.h / (radius + p.h);
  float ft = t * (float)HS_FLUID_DISK_ROWS;
  int j = (int)ft;
  if (j > HS_FLUID_DISK_ROWS - 1) j = HS_FLUID_DISK_ROWS - 1;
  if (j < 0) j = 0;
  float wt = ft - (float)j;
  int row = 2 * (p.table_size + 1);
  float slope0, slope1;
  float a0 = hs_fluid_wall_share(s, disk_table + j * row, p, &slope0);
  float a1 = hs_fluid_wall_share(s, disk_table + (j + 1) * row, p, &slope1);
  *slope = slope0 + (slope1 - slope0) * wt;
  return a0 + (a1 - a0) * wt;
}

/* The share of the kernel that large particle (centre c, radius R) covers
 * at x (from the disk table at s = |x - c| - R, clamped at 0 inside the
 * disk), and its gradient with respect to x in *grad; 0 from R + h on. */
HS_FN float hs_fluid_disk_share(hs_float2 x, hs_float2 c, float radius, HS_GLOBAL const float* disk_table,
                                hs_fluid_params p, hs_float2* grad) {
  hs_float2 d = x - c;
  float r2 = d.x * d.x + d.y * d.y;
  float reach = radius + p.h;
  *grad = hs_make_float2(0.0f, 0.0f);
  if (r2 >= reach * reach || r2 == 0.0f) return 0.0f;
  float r = hs_sqrt(r2);
  float s = r - radius;
  float da;
  float share = hs_fluid_disk_table_share(s > 0.0f ? s : 0.0f, radius, disk_table, p, &da);
  *grad = d * (da * p.inv_h / r);
  return share;
}

/* The large particles as the fluid's passes see them (views, never copied
 * between host and device): their state at the step's start and their grid
 * (p.large_grid: cell_start and cell_count per cell, cell_index the large
 * indices in cell order, ascending within a cell). */
typedef struct {
  HS_GLOBAL const hs_float2* centre;
  HS_GLOBAL const float* radius;
  HS_GLOBAL const hs_float2* velocity;
  HS_GLOBAL const unsigned int* cell_start;
  HS_GLOBAL const unsigned int* cell_count;
  HS_GLOBAL const unsigned int* cell_index;
  HS_GLOBAL const float* table; /* the disk table */
} hs_fluid_disks;

/* The cell of x on the large particles' grid, clamped into it (NaN counts
 * as below): a large particle outside the domain still meets the fluid
 * beside it. Cells are at least 2 R_max + max(h, wall_gap) wide, so every
 * large particle within R + max(h, wall_gap) of x is in the 3x3 block
 * around x's cell (clamping both sides keeps them within one cell). */
HS_FN int hs_fluid_large_cell(hs_grid g, hs_float2 x) {
  float fx = hs_floor((x.x - g.origin_x) * g.inv_cell_size);
  float fy = hs_floor((x.y - g.origin_y) * g.inv_cell_size);
  fx = fx > 0.0f ? fx : 0.0f;
  fy = fy > 0.0f ? fy : 0.0f;
  fx = fx < (float)(g.nx - 1) ? fx : (float)(g.nx - 1);
  fy = fy < (float)(g.ny - 1) ? fy : (float)(g.ny - 1);
  return (int)fy * g.nx + (int)fx;
}

/* Whether large-grid cells a and b are neighbours (or the same). */
HS_FN int hs_fluid_large_near(hs_grid g, int a, int b) {
  int dx = a % g.nx - b % g.nx, dy = a / g.nx - b / g.nx;
  return dx >= -1 && dx <= 1 && dy >= -1 && dy <= 1;
}

/* The fluid-grid cells [x0, x1] x [y0, y1] that large particle (c, R)
 * gathers its reaction over: those under c +- (R + p.large_reach). */
HS_FN void hs_fluid_gather_span(hs_float2 c, float radius, hs_fluid_params p, int* x0, int* x1, int* y0, int* y1) {
  float reach = radius + p.large_reach;
  hs_cell_span(c.x - reach, c.x + reach, p.grid.origin_x, p.grid.inv_cell_size, p.grid.nx, x0, x1);
  hs_cell_span(c.y - reach, c.y + reach, p.grid.origin_y, p.grid.inv_cell_size, p.grid.ny, y0, y1);
}

/* Whether fluid-grid cell `cell` (a particle's cell_of) is one that large
 * particle (c, R) gathers over. A fluid particle meets a large particle
 * only where this holds and the large particle is in the 3x3 block of its
 * large-grid cell: the same pairs on the fluid's side and the large
 * particle's, so every push has its reaction (the span's margin, h beyond
 * the reach, covers the drift since the grid was built). */
HS_FN int hs_fluid_in_gather(int cell, hs_float2 c, float radius, hs_fluid_params p) {
  if (cell < 0) return 0;
  int x0, x1, y0, y1;
  hs_fluid_gather_span(c, radius, p, &x0, &x1, &y0, &y1);
  int cx = cell % p.grid.nx, cy = cell / p.grid.nx;
  return cx >= x0 && cx <= x1 && cy >= y0 && cy <= y1;
}

/* The runs of cell_index of the large particles in the 3x3 block around
 * x's large cell (empty without large particles): visited in order, the
 * rows bottom to top and ascending index within a cell. */
HS_FN void hs_fluid_disk_runs(hs_float2 x, hs_fluid_disks d, hs_fluid_params p, unsigned int* begin,
                              unsigned int* end) {
  hs_block_runs(p.large_count > 0 ? hs_fluid_large_cell(p.large_grid, x) : -1, p.large_grid, d.cell_start,
                d.cell_count, begin, end);
}

/* The sum of hs_fluid_disk_share over the large particles that meet a fluid
 * particle at x in fluid cell `cell`, in the block's order, and its gradient
 * in *grad. */
HS_FN float hs_fluid_disks_density(hs_float2 x, int cell, hs_fluid_disks d, hs_fluid_params p, hs_float2* grad) {
  float share = 0.0f;
  hs_float2 g = hs_make_float2(0.0f, 0.0f);
  unsigned int begin[3], end[3];
  hs_fluid_disk_runs(x, d, p, begin, end);
  for (int k = 0; k < 3; ++k) {
    for (unsigned int s = begin[k]; s < end[k]; ++s) {
      int l = (int)d.cell_index[s];
      hs_float2 gk;
      hs_float2 c = d.centre[l];
      float radius = d.radius[l];
      float sk = hs_fluid_disk_share(x, c, radius, d.table, p, &gk);
      /* Beyond R + h the share is 0: the span test only where it counts. */
      if (sk == 0.0f && gk.x == 0.0f && gk.y == 0.0f) continue;
      if (!hs_fluid_in_gather(cell, c, radius, p)) continue;
      share += sk;
      g += gk;
    }
  }
  *grad = g;
  return share;
}

/* PBF's lambda_i = -C_i / (sum_k |grad_k C_i|^2 + epsilon), with the
 * unilateral constraint C_i = max(rho_i / rho0' - 1, 0) (a free surface is
 * never pulled together), rho_i = sum_j m W_spiky2 + the boundary's share
 * (`boundary_share`, with gradient `boundary_grad`: the walls', and the
 * large particles' where they couple). The density relative to rest,
 * rho_i / rho0', goes to *relative_density. */
HS_FN float hs_fluid_lambda_bounded(int i, HS_GLOBAL const hs_float2* position, HS_GLOBAL const int* cell_of,
                                    HS_GLOBAL const unsigned int* cell_start, HS_GLOBAL const unsigned int* cell_count,
                                    HS_GLOBAL const unsigned int* cell_particles, float boundary_share,
                                    hs_float2 boundary_grad, hs_fluid_params p, float* relative_density) {
  hs_float2 xi = position[i];
  float rho = 0.0f;
  float sum_grad2 = 0.0f;
  hs_float2 grad_i = hs_make_float2(0.0f, 0.0f);
  unsigned int begin[3], end[3];
  hs_block_runs(cell_of[i], p.grid, cell_start, cell_count, begin, end);
  for (int k = 0; k < 3; ++k) {
    for (unsigned int s = begin[k]; s < end[k]; ++s) {
      hs_float2 d = xi - position[cell_particles[s]];
      float r2 = d.x * d.x + d.y * d.y;
      if (r2 >= p.h * p.h) continue;
      float r = hs_sqrt(r2);
      rho += hs_fluid_w2(r, p);
      if (r2 == 0.0f) continue;
      hs_float2 g = hs_fluid_grad(d, r, p);
      grad_i += g;
      sum_grad2 += g.x * g.x + g.y * g.y;
    }
  }
  float relative = rho * p.mass * p.inv_rest_density + boundary_share;
  *relative_density = relative;
  float c = relative - 1.0f;
  if (!(c > 0.0f)) return 0.0f;
  grad_i += boundary_grad;
  return -c / (grad_i.x * grad_i.x + grad_i.y * grad_i.y + sum_grad2 + p.relaxation);
}

/* hs_fluid_lambda_bounded with the walls as the only boundary. */
HS_FN float hs_fluid_lambda(int i, HS_GLOBAL const hs_float2* position, HS_GLOBAL const int* cell_of,
                            HS_GLOBAL const unsigned int* cell_start, HS_GLOBAL const unsigned int* cell_count,
                            HS_GLOBAL const unsigned int* cell_particles, HS_GLOBAL const hs_wall* walls,
                            HS_GLOBAL const float* table, hs_fluid_params p, float* relative_density) {
  hs_float2 grad_wall;
  float wall_share = hs_fluid_wall_density(position[i], walls, table, p, &grad_wall);
  return hs_fluid_lambda_bounded(i, position, cell_of, cell_start, cell_count, cell_particles, wall_share, grad_wall,
                                 p, relative_density);
}

/* The pairs' part of PBF's position correction of particle i,
 * sum_j (lambda_i + lambda_j) (m / rho0') grad W_ij, uncapped. */
HS_FN hs_float2 hs_fluid_pair_correction(int i, HS_GLOBAL const hs_float2* position, HS_GLOBAL const float* lambda,
                                         HS_GLOBAL const int* cell_of, HS_GLOBAL const unsigned int* cell_start,
                                         HS_GLOBAL const unsigned int* cell_count,
                                         HS_GLOBAL const unsigned int* cell_particles, hs_fluid_params p) {
  hs_float2 xi = position[i];
  float li = lambda[i];
  hs_float2 dx = hs_make_float2(0.0f, 0.0f);
  unsigned int begin[3], end[3];
  hs_block_runs(cell_of[i], p.grid, cell_start, cell_count, begin, end);
  for (int k = 0; k < 3; ++k) {
    for (unsigned int s = begin[k]; s < end[k]; ++s) {
      int j = (int)cell_particles[s];
      hs_float2 d = xi - position[j];
      float r2 = d.x * d.x + d.y * d.y;
      if (r2 >= p.h * p.h || r2 == 0.0f) continue;
      dx += hs_fluid_grad(d, hs_sqrt(r2), p) * (li + lambda[j]);
    }
  }
  return dx;
}

/* The blow-up check of a fluid particle's step from `start` to x with
 * velocity v: a non-finite value, or a step longer than sqrt(max_move2);
 * the hs_failure code (HS_NO_FAILURE when all is well). */
HS_FN unsigned int hs_fluid_step_failure(hs_float2 x, hs_float2 v, hs_float2 start, unsigned int id,
                                         float max_move2) {
  hs_float2 step = x - start;
  if (!(hs_isfinite(x.x) && hs_isfinite(x.y) && hs_isfinite(v.x) && hs_isfinite(v.y)))
    return hs_failure(id, HS_STEP_NON_FINITE);
  if (step.x * step.x + step.y * step.y > max_move2) return hs_failure(id, HS_STEP_TOO_FAST);
  return HS_NO_FAILURE;
}

/* The factor that caps a correction's length at p.max_correction (1 when
 * it is shorter). */
HS_FN float hs_fluid_cap_factor(hs_float2 dx, hs_fluid_params p) {
  float len2 = dx.x * dx.x + dx.y * dx.y;
  return len2 > p.max_correction * p.max_correction ? p.max_correction / hs_sqrt(len2) : 1.0f;
}

/* PBF's position correction of particle i, dx_i = sum_j (lambda_i + lambda_j)
 * (m / rho0') grad W_ij + lambda_i grad(walls' share), its length capped at
 * p.max_correction. The walls' part goes to *wall_part. */
HS_FN hs_float2 hs_fluid_correction(int i, HS_GLOBAL const hs_float2* position, HS_GLOBAL const float* lambda,
                                    HS_GLOBAL const int* cell_of, HS_GLOBAL const unsigned int* cell_start,
                                    HS_GLOBAL const unsigned int* cell_count,
                                    HS_GLOBAL const unsigned int* cell_particles, HS_GLOBAL const hs_wall* walls,
                                    HS_GLOBAL const float* table, hs_fluid_params p, hs_float2* wall_part) {
  hs_float2 dx = hs_fluid_pair_correction(i, position, lambda, cell_of, cell_start, cell_count, cell_particles, p);
  hs_float2 grad_wall;
  hs_fluid_wall_density(position[i], walls, table, p, &grad_wall);
  hs_float2 from_walls = grad_wall * lambda[i];
  *wall_part = from_walls;
  dx += from_walls;
  return dx * hs_fluid_cap_factor(dx, p);
}

/* Keeps a centre at least p.wall_gap outside the large particles that meet
 * it (fluid cell `cell`, the block of x's large cell on entry), one after
 * another in the block's order, each pushing it along the line from its
 * centre; the push of large particle `which` (-1 for none) goes to
 * *push_of_which. */
HS_FN hs_float2 hs_fluid_keep_outside_disks(hs_float2 x, int cell, hs_fluid_disks d, hs_fluid_params p, int which,
                                            hs_float2* push_of_which) {
  hs_float2 push = hs_make_float2(0.0f, 0.0f);
  unsigned int begin[3], end[3];
  hs_fluid_disk_runs(x, d, p, begin, end);
  for (int k = 0; k < 3; ++k) {
    for (unsigned int s = begin[k]; s < end[k]; ++s) {
      int l = (int)d.cell_index[s];
      hs_float2 c = d.centre[l];
      hs_float2 dl = x - c;
      float r2 = dl.x * dl.x + dl.y * dl.y;
      float reach = d.radius[l] + p.wall_gap;
      if (r2 < reach * reach && r2 > 0.0f && hs_fluid_in_gather(cell, c, d.radius[l], p)) {
        hs_float2 y = c + dl * (reach / hs_sqrt(r2));
        if (l == which) push = y - x;
        x = y;
      }
    }
  }
  *push_of_which = push;
  return x;
}

/* The large particles' part of XSPH: sum_k c A_k (v_k - v_i) over those
 * that meet the particle, the boundary fluid of each disk moving with its
 * centre (large particles do not turn). */
HS_FN hs_float2 hs_fluid_disks_drag(hs_float2 x, hs_float2 vi, int cell, hs_fluid_disks d, hs_fluid_params p) {
  hs_float2 dv = hs_make_float2(0.0f, 0.0f);
  if (!(p.viscosity > 0.0f)) return dv;
  unsigned int begin[3], end[3];
  hs_fluid_disk_runs(x, d, p, begin, end);
  for (int k = 0; k < 3; ++k) {
    for (unsigned int s = begin[k]; s < end[k]; ++s) {
      int l = (int)d.cell_index[s];
      hs_float2 g;
      hs_float2 c = d.centre[l];
      float radius = d.radius[l];
      float share = hs_fluid_disk_share(x, c, radius, d.table, p, &g);
      if (share > 0.0f && hs_fluid_in_gather(cell, c, radius, p))
        dv += (d.velocity[l] - vi) * (p.viscosity * share);
    }
  }
  return dv;
}

/* Keeps a centre at least p.wall_gap from every wall, on the side of each
 * wall where the step started (`start`): a correction can never carry a
 * particle through a wall. Walls in order; within a segment's span the
 * centre is pushed along the wall's normal, beyond its ends away from the
 * end point. */
HS_FN hs_float2 hs_fluid_keep_inside(hs_float2 x, hs_float2 start, HS_GLOBAL const hs_wall* walls,
                                     hs_fluid_params p) {
  for (int w = 0; w < p.wall_count; ++w) {
    hs_wall wall = walls[w];
    float ex = wall.bx - wall.ax, ey = wall.by - wall.ay;
    float side = ex * (start.y - wall.ay) - ey * (start.x - wall.ax) >= 0.0f ? 1.0f : -1.0f;
    float t = ((x.x - wall.ax) * ex + (x.y - wall.ay) * ey) * wall.inv_length2;
    if (t > 0.0f && t < 1.0f) {
      float inv_len = hs_sqrt(wall.inv_length2);
      float signed_dist = side * (ex * (x.y - wall.ay) - ey * (x.x - wall.ax)) * inv_len;
      if (signed_dist < p.wall_gap) {
        hs_float2 n = hs_make_float2(-ey * side * inv_len, ex * side * inv_len);
        x = x + n * (p.wall_gap - signed_dist);
      }
    } else {
      hs_float2 q = hs_wall_closest_point(wall, x);
      hs_float2 d = x - q;
      float dist2 = d.x * d.x + d.y * d.y;
      if (dist2 < p.wall_gap * p.wall_gap && dist2 > 0.0f) x = q + d * (p.wall_gap / hs_sqrt(dist2));
    }
  }
  return x;
}

/* XSPH viscosity: v_i + c sum_{j != i} (m / rho0') (v_j - v_i) W_spiky2(r_ij),
 * symmetric in i and j, so it conserves momentum; the boundary fluid behind
 * each wall moves with the wall and takes part with its share A (no-slip
 * walls, as the boundary viscosity of Akinci et al. 2012). */
HS_FN hs_float2 hs_fluid_xsph(int i, HS_GLOBAL const hs_float2* position, HS_GLOBAL const hs_float2* velocity,
                              HS_GLOBAL const int* cell_of, HS_GLOBAL const unsigned int* cell_start,
                              HS_GLOBAL const unsigned int* cell_count, HS_GLOBAL const unsigned int* cell_particles,
                              HS_GLOBAL const hs_wall* walls, HS_GLOBAL const float* table, hs_fluid_params p) {
  hs_float2 xi = position[i];
  hs_float2 vi = velocity[i];
  hs_float2 sum = hs_make_float2(0.0f, 0.0f);
  unsigned int begin[3], end[3];
  hs_block_runs((p.viscosity > 0.0f) ? cell_of[i] : -1, p.grid, cell_start, cell_count, begin, end);
  for (int k = 0; k < 3; ++k) {
    for (unsigned int s = begin[k]; s < end[k]; ++s) {
      int j = (int)cell_particles[s];
      if (j == i) continue;
      hs_float2 d = xi - position[j];
      float r2 = d.x * d.x + d.y * d.y;
      if (r2 >= p.h * p.h) continue;
      sum += (velocity[j] - vi) * hs_fluid_w2(hs_sqrt(r2), p);
    }
  }
  hs_float2 dv = sum * (p.viscosity * p.mass * p.inv_rest_density);
  if (p.viscosity > 0.0f) {
    for (int w = 0; w < p.wall_count; ++w) {
      hs_float2 q = hs_wall_closest_point(walls[w], xi);
      hs_float2 d = xi - q;
      float s2 = d.x * d.x + d.y * d.y;
      if (s2 >= p.h * p.h) continue;
      float slope;
      float share = hs_fluid_wall_share(hs_sqrt(s2), table, p, &slope);
      dv += (hs_wall_velocity(walls[w], q) - vi) * (p.viscosity * share);
    }
  }
  return vi + dv;
}

/* PBF's lambda_i with the walls and the large particles as boundaries. */
HS_FN float hs_fluid_lambda_coupled(int i, HS_GLOBAL const hs_float2* position, HS_GLOBAL const int* cell_of,
                                    HS_GLOBAL const unsigned int* cell_start, HS_GLOBAL const unsigned int* cell_count,
                                    HS_GLOBAL const unsigned int* cell_particles, HS_GLOBAL const hs_wall* walls,
                                    HS_GLOBAL const float* table, hs_fluid_disks d, hs_fluid_params p,
                                    float* relative_density) {
  hs_float2 grad_wall, grad_disks;
  float wall_share = hs_fluid_wall_density(position[i], walls, table, p, &grad_wall);
  float disk_share = hs_fluid_disks_density(position[i], cell_of[i], d, p, &grad_disks);
  return hs_fluid_lambda_bounded(i, position, cell_of, cell_start, cell_count, cell_particles, wall_share + disk_share,
                                 grad_wall + grad_disks, p, relative_density);
}

/* What one coupled correction of a particle leaves for the large side's
 * gathers and the walls' force. */
typedef struct {
  float cap;          /* the cap's factor on the correction */
  hs_float2 moved;    /* the position after the capped correction */
  int disk_pushed;    /* whether a large particle pushed it */
  hs_float2 wall_push; /* the walls' part: their share of the correction and their push */
} hs_fluid_coupled_record;

/* hs_fluid_correct_coupled up to the walls' keep-inside: the capped
 * correction with the walls and the large particles as boundaries, and
 * with `more_grad` times lambda_i added where `has_more` (a further
 * boundary's share gradient: the rigid bodies', cl/fluid_bodies.h), kept
 * outside the large particles. Sets record's cap, moved and disk_pushed,
 * and wall_push to the walls' share of the correction only. */
HS_FN hs_float2 hs_fluid_correct_coupled_outside(int i, HS_GLOBAL const hs_float2* position,
                                                 HS_GLOBAL const float* lambda, HS_GLOBAL const int* cell_of,
                                                 HS_GLOBAL const unsigned int* cell_start,
                                                 HS_GLOBAL const unsigned int* cell_count,
                                                 HS_GLOBAL const unsigned int* cell_particles,
                                                 HS_GLOBAL const hs_wall* walls, HS_GLOBAL const float* table,
                                                 hs_fluid_disks d, hs_fluid_params p, hs_float2 more_grad,
                                                 int has_more, hs_fluid_coupled_record* record) {
  hs_float2 dx = hs_fluid_pair_correction(i, position, lambda, cell_of, cell_start, cell_count, cell_particles, p);
  hs_float2 grad_wall, grad_disks;
  hs_fluid_wall_density(position[i], walls, table, p, &grad_wall);
  hs_fluid_disks_density(position[i], cell_of[i], d, p, &grad_disks);
  hs_float2 from_walls = grad_wall * lambda[i];
  dx += from_walls;
  dx += grad_disks * lambda[i];
  if (has_more) dx += more_grad * lambda[i];
  float cap = hs_fluid_cap_factor(dx, p);
  hs_float2 moved = position[i] + dx * cap;
  hs_float2 unused;
  hs_float2 outside = hs_fluid_keep_outside_disks(moved, cell_of[i], d, p, -1, &unused);
  record->cap = cap;
  record->moved = moved;
  record->disk_pushed = (outside.x != moved.x || outside.y != moved.y) ? 1 : 0;
  record->wall_push = from_walls;
  return outside;
}

/* PBF's position correction of particle i with the walls and the large
 * particles as boundaries, capped, then kept outside the large particles
 * and inside the walls (on the side of `start`): the corrected position. */
HS_FN hs_float2 hs_fluid_correct_coupled(int i, HS_GLOBAL const hs_float2* position, hs_float2 start,
                                         HS_GLOBAL const float* lambda, HS_GLOBAL const int* cell_of,
                                         HS_GLOBAL const unsigned int* cell_start,
                                         HS_GLOBAL const unsigned int* cell_count,
                                         HS_GLOBAL const unsigned int* cell_particles, HS_GLOBAL const hs_wall* walls,
                                         HS_GLOBAL const float* table, hs_fluid_disks d, hs_fluid_params p,
                                         hs_fluid_coupled_record* record) {
  hs_float2 outside = hs_fluid_correct_coupled_outside(i, position, lambda, cell_of, cell_start, cell_count,
                                                       cell_particles, walls, table, d, p,
                                                       hs_make_float2(0.0f, 0.0f), 0, record);
  hs_float2 corrected = hs_fluid_keep_inside(outside, start, walls, p);
  record->wall_push = record->wall_push + (corrected - outside);
  return corrected;
}

/* The fluid's displacements that large particle l caused in one iteration:
 * over the fluid cells of its gather span (rows bottom to top, within a
 * cell the stored order: ascending id, whatever the slots), its share's
 * gradient times lambda and the cap, and its pushes, for the particles it
 * met in hs_fluid_correct_coupled. Summed in float, in that order. */
HS_FN hs_float2 hs_fluid_large_reaction(int l, HS_GLOBAL const hs_float2* position, HS_GLOBAL const float* lambda,
                                        HS_GLOBAL const float* cap, HS_GLOBAL const hs_float2* moved,
                                        HS_GLOBAL const int* disk_pushed, HS_GLOBAL const int* cell_of,
                                        HS_GLOBAL const unsigned int* cell_start,
                                        HS_GLOBAL const unsigned int* cell_count,
                                        HS_GLOBAL const unsigned int* cell_particles, hs_fluid_disks d,
                                        hs_fluid_params p) {
  hs_float2 c = d.centre[l];
  float radius = d.radius[l];
  int large_cell = hs_fluid_large_cell(p.large_grid, c);
  int x0, x1, y0, y1;
  hs_fluid_gather_span(c, radius, p, &x0, &x1, &y0, &y1);
  hs_float2 sum = hs_make_float2(0.0f, 0.0f);
  if (x0 > x1) return sum;
  for (int y = y0; y <= y1; ++y) {
    int row = y * p.grid.nx;
    unsigned int begin = cell_start[row + x0], end = cell_start[row + x1] + cell_count[row + x1];
    for (unsigned int s = begin; s < end; ++s) {
      int i = (int)cell_particles[s];
      hs_float2 part = hs_make_float2(0.0f, 0.0f);
      hs_float2 g;
      float share = hs_fluid_disk_share(position[i], c, radius, d.table, p, &g);
      if ((share != 0.0f || g.x != 0.0f || g.y != 0.0f) &&
          hs_fluid_large_near(p.large_grid, large_cell, hs_fluid_large_cell(p.large_grid, position[i])))
        part = g * lambda[i] * cap[i];
      if (disk_pushed[i]) {
        hs_float2 push;
        hs_fluid_keep_outside_disks(moved[i], cell_of[i], d, p, l, &push);
        part += push;
      }
      sum += part;
    }
  }
  return sum;
}

/* The drag of large particle l's boundary fluid on the fluid, sum of
 * c A (v_l - v_i) over the particles it met in hs_fluid_disks_drag, in the
 * order of hs_fluid_large_reaction; 0 without viscosity. */
HS_FN hs_float2 hs_fluid_large_drag(int l, HS_GLOBAL const hs_float2* position, HS_GLOBAL const hs_float2* velocity,
                                    HS_GLOBAL const unsigned int* cell_start, HS_GLOBAL const unsigned int* cell_count,
                                    HS_GLOBAL const unsigned int* cell_particles, hs_fluid_disks d,
                                    hs_fluid_params p) {
  hs_float2 sum = hs_make_float2(0.0f, 0.0f);
  if (!(p.viscosity > 0.0f)) return sum;
  hs_float2 c = d.centre[l];
  float radius = d.radius[l];
  hs_float2 vl = d.velocity[l];
  int large_cell = hs_fluid_large_cell(p.large_grid, c);
  int x0, x1, y0, y1;
  hs_fluid_gather_span(c, radius, p, &x0, &x1, &y0, &y1);
  if (x0 > x1) return sum;
  for (int y = y0; y <= y1; ++y) {
    int row = y * p.grid.nx;
    unsigned int begin = cell_start[row + x0], end = cell_start[row + x1] + cell_count[row + x1];
    for (unsigned int s = begin; s < end; ++s) {
      int i = (int)cell_particles[s];
      hs_float2 g;
      float share = hs_fluid_disk_share(position[i], c, radius, d.table, p, &g);
      if (share > 0.0f &&
          hs_fluid_large_near(p.large_grid, large_cell, hs_fluid_large_cell(p.large_grid, position[i])))
        sum += (vl - velocity[i]) * (p.viscosity * share);
    }
  }
  return sum;
}

#endif /* HS_CL_FLUID_H */
