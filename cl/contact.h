/* The contact model: linear spring-dashpot with Coulomb-limited tangential
 * damping (docs/physics.md), for disk-disk and disk-wall contacts. */
#ifndef HS_CL_CONTACT_H
#define HS_CL_CONTACT_H

#include "cl/platform.h"
#include "cl/types.h"

/* hs_contact_force from the unit normal n (from i towards j) and the
 * overlap (> 0): the form a disk-polygon contact gives. */
HS_FN hs_float2 hs_normal_contact_force(hs_float2 n, float overlap, hs_float2 v_rel, float stiffness,
                                        float damping, float friction, float inv_dt) {
  float v_n = v_rel.x * n.x + v_rel.y * n.y; /* > 0 when separating */
  float v_cap = overlap * inv_dt;
  float v_damped = v_n > v_cap ? v_cap : (v_n < -v_cap ? -v_cap : v_n);
  float repulsion = stiffness * overlap - damping * v_damped;
  hs_float2 force = n * (-repulsion);
  if (friction > 0.0f) {
    hs_float2 v_t = v_rel - n * v_n;
    float limit = friction * (repulsion < 0.0f ? -repulsion : repulsion);
    float vt2 = v_t.x * v_t.x + v_t.y * v_t.y;
    /* tangential damping c*v_t, capped at mu*|F_n| */
    if (damping * damping * vt2 > limit * limit) {
      force += v_t * (limit / hs_sqrt(vt2));
    } else {
      force += v_t * damping;
    }
  }
  return force;
}

/* Force on body i from a contact with body j.
 *   d     = x_j - x_i (for a wall: closest point on the wall - x_i)
 *   v_rel = v_j - v_i
 *   reach = r_i + r_j (for a wall: r_i)
 * The dashpot sees the normal speed capped at overlap / dt: in the step where
 * a contact begins or ends the disks overlap for only part of the step, and
 * an uncapped dashpot would act for all of it (an O(dt) error in the
 * restitution that depends on where in a step the contact starts).
 * Antisymmetric to the last bit: swapping i and j negates d and v_rel exactly,
 * hence negates the result exactly, so pair forces conserve momentum. */
HS_FN hs_float2 hs_contact_force(hs_float2 d, hs_float2 v_rel, float reach, float stiffness,
                                 float damping, float friction, float inv_dt) {
  float dist2 = d.x * d.x + d.y * d.y;
  if (dist2 >= reach * reach || dist2 == 0.0f) return hs_make_float2(0.0f, 0.0f);
  float dist = hs_sqrt(dist2);
  float inv_dist = 1.0f / dist;
  hs_float2 n = d * inv_dist; /* from i towards j */
  return hs_normal_contact_force(n, reach - dist, v_rel, stiffness, damping, friction, inv_dt);
}

/* Whether a contact exists: exactly the case where hs_contact_force can be
 * nonzero. Paths that skip pairs (a broadphase) add only touching pairs, and
 * so does every other path, so all sum the same terms in the same order. */
HS_FN int hs_touching(hs_float2 d, float reach) {
  float dist2 = d.x * d.x + d.y * d.y;
  return dist2 < reach * reach && dist2 != 0.0f;
}

/* Damping coefficient of a pair: c = 2 zeta sqrt(k m_eff) + offset, from
 * two_zeta_sqrt_k = 2 zeta sqrt(k), the inverse masses (0 for a wall) and the
 * time-step calibration offset (docs/physics.md), so that a binary collision
 * rebounds with the material's restitution. */
HS_FN float hs_pair_damping(float two_zeta_sqrt_k, float offset, float inv_mass_i, float inv_mass_j) {
  return two_zeta_sqrt_k * hs_sqrt(1.0f / (inv_mass_i + inv_mass_j)) + offset;
}

/* `f` plus large particle j's force on large particle i (position x,
 * velocity v, radius r, inverse mass), unchanged when they do not touch: the
 * large-large term of every path (the reference, the pool and the gpu mode's
 * kernel), each calling it over its candidates j != i in ascending order. */
HS_FN hs_float2 hs_add_large_pair_force(hs_float2 f, hs_float2 xi, hs_float2 vi, float ri, float inv_mass_i,
                                        hs_float2 xj, hs_float2 vj, float rj, float inv_mass_j, float stiffness,
                                        float two_zeta_sqrt_k, float damping_offset, float friction, float inv_dt) {
  hs_float2 d = xj - xi;
  float reach = ri + rj;
  if (!hs_touching(d, reach)) return f;
  float c = hs_pair_damping(two_zeta_sqrt_k, damping_offset, inv_mass_i, inv_mass_j);
  return f + hs_contact_force(d, vj - vi, reach, stiffness, c, friction, inv_dt);
}

/* Closest point of a wall segment to p. */
HS_FN hs_float2 hs_wall_closest_point(hs_wall w, hs_float2 p) {
  float ex = w.bx - w.ax, ey = w.by - w.ay;
  float t = ((p.x - w.ax) * ex + (p.y - w.ay) * ey) * w.inv_length2;
  t = t < 0.0f ? 0.0f : (t > 1.0f ? 1.0f : t);
  return hs_make_float2(w.ax + t * ex, w.ay + t * ey);
}

/* The velocity of wall w's group at point q on it: v + omega x (q - pivot). */
HS_FN hs_float2 hs_wall_velocity(hs_wall w, hs_float2 q) {
  hs_float2 arm = q - hs_make_float2(w.pivot_x, w.pivot_y);
  return hs_make_float2(w.vx - w.angular_velocity * arm.y, w.vy + w.angular_velocity * arm.x);
}

/* Force on a disk (position p, velocity v, radius r) from one wall. Most
 * disks are far from most walls: the distance to the wall's line, which is
 * no more than the distance to the segment, rules them out first. */
HS_FN hs_float2 hs_wall_force(hs_wall w, hs_float2 p, hs_float2 v, float radius, float stiffness,
                              float damping, float friction, float inv_dt) {
  float cross = (w.bx - w.ax) * (p.y - w.ay) - (w.by - w.ay) * (p.x - w.ax);
  if (cross * cross * w.inv_length2 >= radius * radius) return hs_make_float2(0.0f, 0.0f);
  hs_float2 q = hs_wall_closest_point(w, p);
  return hs_contact_force(q - p, hs_wall_velocity(w, q) - v, radius, stiffness, damping, friction, inv_dt);
}

#endif /* HS_CL_CONTACT_H */
