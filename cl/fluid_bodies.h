/* The rigid bodies as boundaries of the fluid (docs/physics.md, "Coupling
 * with rigid bodies"): every body shape (cl/types.h hs_body_shape) is a
 * solid of boundary fluid, as the walls and the large particles are. Its
 * share of the kernel at a fluid particle enters the density constraint and
 * the position correction, keep-outside projects a particle out of it, and
 * XSPH drags the particle with the body's velocity there; the reactions go
 * to the body's fixed-point sums (cl/bodies.h hs_fixed_add), which do not
 * depend on the order they are added in. Per-particle functions, shapes in
 * index order: the same sums on every path. */
#ifndef HS_CL_FLUID_BODIES_H
#define HS_CL_FLUID_BODIES_H

#include "cl/platform.h"
#include "cl/types.h"
#include "cl/bodies.h"
#include "cl/fluid.h"

/* The signed distance from x to a shape's surface (negative inside), the
 * closest surface point in *q and the unit normal out of the shape there in
 * *n. A polygon: outside, the nearest of its edges (segments, so a vertex
 * where it is nearest); inside, the face of greatest separation. */
HS_FN float hs_fluid_shape_distance(HS_GLOBAL const hs_body_shape* s, hs_float2 x, hs_float2* q, hs_float2* n) {
  if (s->vertex_count == 0) {
    hs_float2 c = hs_make_float2(s->x[0], s->y[0]);
    hs_float2 d = x - c;
    float r2 = d.x * d.x + d.y * d.y;
    float r = hs_sqrt(r2);
    *n = r2 > 0.0f ? d * (1.0f / r) : hs_make_float2(0.0f, 1.0f);
    *q = c + *n * s->radius;
    return r - s->radius;
  }
  int best_edge = 0;
  float best = -3.0e38f;
  for (int e = 0; e < s->vertex_count; ++e) {
    float sep = s->normal_x[e] * (x.x - s->x[e]) + s->normal_y[e] * (x.y - s->y[e]);
    if (sep > best) {
      best = sep;
      best_edge = e;
    }
  }
  if (best <= 0.0f) { /* inside: out through the nearest face */
    *n = hs_make_float2(s->normal_x[best_edge], s->normal_y[best_edge]);
    *q = x - *n * best;
    return best;
  }
  float best_d2 = 3.0e38f;
  hs_float2 closest = x;
  for (int e = 0; e < s->vertex_count; ++e) {
    int next = e + 1 < s->vertex_count ? e + 1 : 0;
    hs_float2 a = hs_make_float2(s->x[e], s->y[e]);
    hs_float2 ab = hs_make_float2(s->x[next], s->y[next]) - a;
    hs_float2 ax = x - a;
    float t = (ax.x * ab.x + ax.y * ab.y) / (ab.x * ab.x + ab.y * ab.y);
    t = t < 0.0f ? 0.0f : (t > 1.0f ? 1.0f : t);
    hs_float2 c = a + ab * t;
    hs_float2 d = x - c;
    float d2 = d.x * d.x + d.y * d.y;
    if (d2 < best_d2) {
      best_d2 = d2;
      closest = c;
    }
  }
  float dist = hs_sqrt(best_d2);
  *q = closest;
  *n = (x - closest) * (1.0f / dist);
  return dist;
}

/* Whether x is within `reach` of the shape's bounding box (most particles
 * are far from most shapes). */
HS_FN int hs_fluid_shape_near(HS_GLOBAL const hs_body_shape* s, hs_float2 x, float reach) {
  return x.x > s->min_x - reach && x.x < s->max_x + reach && x.y > s->min_y - reach && x.y < s->max_y + reach;
}

/* A polygon's share of the kernel at x, as the product over its edges of
 * the fraction f_e of the kernel inside each edge's half plane (a convex
 * polygon is their intersection): f_e = A(s_e) / A_full at signed distance
 * s_e = n_e . (x - v_e) outside, 1 - A(-s_e) / A_full inside (A the walls'
 * half-plane table, A_full = 2 A(0) the whole kernel's share). Exact along
 * a face farther than h from the other edges' lines, and at a right
 * angle's apex (a quarter); elsewhere near a corner an approximation, as
 * the kernel does not factorise along the two edges (docs/physics.md gives
 * its error). The gradient with respect to x in *grad; 0 from h outside
 * any edge. */
HS_FN float hs_fluid_polygon_share(HS_GLOBAL const hs_body_shape* s, hs_float2 x, HS_GLOBAL const float* table,
                                   hs_fluid_params p, hs_float2* grad) {
  float full = 2.0f * table[0];
  float f[HS_MAX_POLYGON_VERTICES], df[HS_MAX_POLYGON_VERTICES];
  *grad = hs_make_float2(0.0f, 0.0f);
  for (int e = 0; e < s->vertex_count; ++e) {
    float se = s->normal_x[e] * (x.x - s->x[e]) + s->normal_y[e] * (x.y - s->y[e]);
    if (!(se < p.h)) return 0.0f;
    float slope;
    float a = hs_fluid_wall_share(se >= 0.0f ? se : -se, table, p, &slope);
    f[e] = (se >= 0.0f ? a : full - a) / full;
    df[e] = slope * p.inv_h / full; /* d f_e / d s_e, either side */
  }
  float product = 1.0f;
  hs_float2 g = hs_make_float2(0.0f, 0.0f);
  for (int e = 0; e < s->vertex_count; ++e) {
    product *= f[e];
    float others = 1.0f;
    for (int k = 0; k < s->vertex_count; ++k)
      if (k != e) others *= f[k];
    g += hs_make_float2(s->normal_x[e], s->normal_y[e]) * (others * df[e] * full);
  }
  *grad = g;
  return product * full;
}

/* The share of the kernel that a shape covers at x, and its gradient with
 * respect to x in *grad, the closest surface point in *q (where its
 * reactions act); 0 from h on. A circle: the large particles' disk table
 * (clamped at the surface inside); a polygon: hs_fluid_polygon_share. */
HS_FN float hs_fluid_shape_share(HS_GLOBAL const hs_body_shape* s, hs_float2 x, HS_GLOBAL const float* table,
                                 HS_GLOBAL const float* disk_table, hs_fluid_params p, hs_float2* grad,
                                 hs_float2* q) {
  *grad = hs_make_float2(0.0f, 0.0f);
  *q = x;
  if (!hs_fluid_shape_near(s, x, p.h)) return 0.0f;
  hs_float2 n;
  float dist = hs_fluid_shape_distance(s, x, q, &n);
  if (!(dist < p.h)) return 0.0f;
  if (s->vertex_count > 0) return hs_fluid_polygon_share(s, x, table, p, grad);
  float da;
  float share = hs_fluid_disk_table_share(dist > 0.0f ? dist : 0.0f, s->radius, disk_table, p, &da);
  *grad = n * (da * p.inv_h);
  return share;
}

/* The sum of hs_fluid_shape_share over `count` shapes, in index order, and
 * its gradient in *grad. */
HS_FN float hs_fluid_shapes_density(hs_float2 x, HS_GLOBAL const hs_body_shape* shapes, int count,
                                    HS_GLOBAL const float* table, HS_GLOBAL const float* disk_table,
                                    hs_fluid_params p, hs_float2* grad) {
  float share = 0.0f;
  hs_float2 g = hs_make_float2(0.0f, 0.0f);
  for (int k = 0; k < count; ++k) {
    hs_float2 gk, q;
    share += hs_fluid_shape_share(&shapes[k], x, table, disk_table, p, &gk, &q);
    g += gk;
  }
  *grad = g;
  return share;
}

/* Adds a force f on the body of shape s, acting at the point `at`, and its
 * torque about the body's centre, to the body's reaction sums (a kinematic
 * shape, body -1, takes none). */
HS_FN void hs_fluid_add_body_reaction(HS_GLOBAL const hs_body_shape* s, hs_float2 f, hs_float2 at,
                                      hs_body_params bp, HS_GLOBAL unsigned int* body_sums) {
  if (s->body < 0) return;
  hs_float2 arm = at - hs_make_float2(s->centre_x, s->centre_y);
  float torque = arm.x * f.y - arm.y * f.x;
  HS_GLOBAL unsigned int* sum = body_sums + HS_BODY_SUM_WORDS * s->body;
  hs_fixed_add(sum, (hs_long)(f.x * bp.force_scale));
  hs_fixed_add(sum + 2, (hs_long)(f.y * bp.force_scale));
  hs_fixed_add(sum + 4, (hs_long)(torque * bp.torque_scale));
}

/* The bodies' part of one iteration's correction of a fluid particle: given
 * its predicted position xp, lambda_i times the cap's factor
 * (`lambda_capped`) and its position after the correction (`moved`),
 * returns it kept at least p.wall_gap outside every shape (shapes in order,
 * each pushing it out along its normal), and adds to each body the reaction
 * of what it did to the particle: minus m dx / dt^2 of its share of the
 * correction (lambda_capped grad A_b at xp) and of its push. */
HS_FN hs_float2 hs_fluid_shapes_correct(hs_float2 xp, hs_float2 moved, float lambda_capped,
                                        HS_GLOBAL const hs_body_shape* shapes, int count,
                                        HS_GLOBAL const float* table, HS_GLOBAL const float* disk_table,
                                        hs_fluid_params p, hs_body_params bp, HS_GLOBAL unsigned int* body_sums) {
  float per_dx = -p.mass * p.inv_dt * p.inv_dt;
  hs_float2 x = moved;
  for (int k = 0; k < count; ++k) {
    HS_GLOBAL const hs_body_shape* s = &shapes[k];
    hs_float2 g, q;
    if (lambda_capped != 0.0f && hs_fluid_shape_share(s, xp, table, disk_table, p, &g, &q) > 0.0f)
      hs_fluid_add_body_reaction(s, g * (lambda_capped * per_dx), q, bp, body_sums);
    if (!hs_fluid_shape_near(s, x, p.wall_gap)) continue;
    hs_float2 n;
    float dist = hs_fluid_shape_distance(s, x, &q, &n);
    if (!(dist < p.wall_gap)) continue;
    hs_float2 y = q + n * p.wall_gap;
    hs_fluid_add_body_reaction(s, (y - x) * per_dx, q, bp, body_sums);
    x = y;
  }
  return x;
}

/* The velocity of shape s's body at the point q: v + omega x (q - centre). */
HS_FN hs_float2 hs_fluid_shape_velocity(HS_GLOBAL const hs_body_shape* s, hs_float2 q) {
  hs_float2 arm = q - hs_make_float2(s->centre_x, s->centre_y);
  return hs_make_float2(s->vx - s->angular_velocity * arm.y, s->vy + s->angular_velocity * arm.x);
}

/* The bodies' part of XSPH: sum_b c A_b (v_b(q_b) - v_i), the boundary fluid
 * of each body moving with the body at the closest surface point q_b; each
 * body takes the reaction, minus m dv / dt of its part, at q_b. */
HS_FN hs_float2 hs_fluid_shapes_drag(hs_float2 x, hs_float2 vi, HS_GLOBAL const hs_body_shape* shapes, int count,
                                     HS_GLOBAL const float* table, HS_GLOBAL const float* disk_table,
                                     hs_fluid_params p, hs_body_params bp, HS_GLOBAL unsigned int* body_sums) {
  hs_float2 dv = hs_make_float2(0.0f, 0.0f);
  if (!(p.viscosity > 0.0f)) return dv;
  float per_dv = -p.mass * p.inv_dt;
  for (int k = 0; k < count; ++k) {
    HS_GLOBAL const hs_body_shape* s = &shapes[k];
    hs_float2 g, q;
    float share = hs_fluid_shape_share(s, x, table, disk_table, p, &g, &q);
    if (!(share > 0.0f)) continue;
    hs_float2 part = (hs_fluid_shape_velocity(s, q) - vi) * (p.viscosity * share);
    hs_fluid_add_body_reaction(s, part * per_dv, q, bp, body_sums);
    dv += part;
  }
  return dv;
}

/* PBF's lambda_i with the walls, the large particles and the body shapes
 * as boundaries (hs_fluid_lambda_coupled with the shapes' share added). */
HS_FN float hs_fluid_lambda_bodies(int i, HS_GLOBAL const hs_float2* position, HS_GLOBAL const int* cell_of,
                                   HS_GLOBAL const unsigned int* cell_start, HS_GLOBAL const unsigned int* cell_count,
                                   HS_GLOBAL const unsigned int* cell_particles, HS_GLOBAL const hs_wall* walls,
                                   HS_GLOBAL const float* table, hs_fluid_disks d,
                                   HS_GLOBAL const hs_body_shape* shapes, int shape_count, hs_fluid_params p,
                                   float* relative_density) {
  hs_float2 grad_wall, grad_disks, grad_bodies;
  float wall_share = hs_fluid_wall_density(position[i], walls, table, p, &grad_wall);
  float disk_share = hs_fluid_disks_density(position[i], cell_of[i], d, p, &grad_disks);
  float body_share = hs_fluid_shapes_density(position[i], shapes, shape_count, table, d.table, p, &grad_bodies);
  return hs_fluid_lambda_bounded(i, position, cell_of, cell_start, cell_count, cell_particles,
                                 wall_share + disk_share + body_share, grad_wall + grad_disks + grad_bodies, p,
                                 relative_density);
}

/* hs_fluid_correct_coupled with the body shapes as boundaries too: their
 * share's gradient in the correction, then kept outside the large
 * particles, the shapes (their reactions to body_sums) and inside the
 * walls. Per particle, shapes in index order: no slot order enters. */
HS_FN hs_float2 hs_fluid_correct_bodies(int i, HS_GLOBAL const hs_float2* position, hs_float2 start,
                                        HS_GLOBAL const float* lambda, HS_GLOBAL const int* cell_of,
                                        HS_GLOBAL const unsigned int* cell_start,
                                        HS_GLOBAL const unsigned int* cell_count,
                                        HS_GLOBAL const unsigned int* cell_particles, HS_GLOBAL const hs_wall* walls,
                                        HS_GLOBAL const float* table, hs_fluid_disks d,
                                        HS_GLOBAL const hs_body_shape* shapes, int shape_count, hs_fluid_params p,
                                        hs_body_params bp, HS_GLOBAL unsigned int* body_sums,
                                        hs_fluid_coupled_record* record) {
  hs_float2 grad_bodies;
  hs_fluid_shapes_density(position[i], shapes, shape_count, table, d.table, p, &grad_bodies);
  hs_float2 outside = hs_fluid_correct_coupled_outside(i, position, lambda, cell_of, cell_start, cell_count,
                                                       cell_particles, walls, table, d, p, grad_bodies, 1, record);
  hs_float2 clear = hs_fluid_shapes_correct(position[i], outside, lambda[i] * record->cap, shapes, shape_count, table,
                                            d.table, p, bp, body_sums);
  hs_float2 corrected = hs_fluid_keep_inside(clear, start, walls, p);
  record->wall_push = record->wall_push + (corrected - clear);
  return corrected;
}

#endif /* HS_CL_FLUID_BODIES_H */
