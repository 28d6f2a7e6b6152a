/* The contact model (docs/physics.md, "Contact law"): a linear
 * spring-dashpot along the normal and, by default, a Cundall-Strack
 * tangential spring with history and an optional rolling spring, both
 * limited by Coulomb; or the older viscous law (a tangential dashpot capped
 * at mu |F_n|, disks that do not rotate). For disk-disk, disk-wall and
 * disk-shape contacts. */
#ifndef HS_CL_CONTACT_H
#define HS_CL_CONTACT_H

#include "cl/platform.h"
#include "cl/types.h"

/* Contact keys: who the other side of a contact is, unique within a step
 * and the same whatever the slot order (small particles are keyed by id). */
#define HS_NO_CONTACT (-1)
#define HS_KEY_LARGE 0x10000000 /* + large index */
#define HS_KEY_WALL 0x20000000  /* + wall index */
#define HS_KEY_SHAPE 0x30000000 /* + body shape index */

/* Width of a small particle's contact table: its contacts with small
 * particles, walls and shapes (a large particle's contacts with small ones
 * live in the large particle's table). Equal disks touch at most 6 others
 * without deep overlap. */
#define HS_SMALL_CONTACTS 10

/* One particle's rows of the contact tables during one step: last step's
 * contacts (read) and this step's (written in the order they are met). A
 * row ends at its width or at the first HS_NO_CONTACT key. */
typedef struct {
  HS_GLOBAL const hs_contact* old_row;
  HS_GLOBAL hs_contact* new_row;
  int width;
  int old_count; /* old_row's entries that may hold a contact: width, or the row's
                    length where the caller knows it (the search then never
                    reads the lines of a row that holds nothing) */
  int next_old;  /* where the next search of old_row starts (hs_history_of) */
  int count;    /* entries written to new_row */
  int overflow; /* a contact found no room: the step fails (HS_STEP_CONTACTS_FULL) */
} hs_contact_rows;

HS_FN hs_contact_rows hs_rows_begin(HS_GLOBAL const hs_contact* old_table, HS_GLOBAL hs_contact* new_table,
                                    int slot, int width) {
  hs_contact_rows r;
  r.old_row = old_table + slot * width;
  r.new_row = new_table + slot * width;
  r.width = width;
  r.old_count = width;
  r.next_old = 0;
  r.count = 0;
  r.overflow = 0;
  return r;
}

/* The same rows after an earlier pass wrote some of this step's contacts
 * (and ended the row). */
HS_FN hs_contact_rows hs_rows_resume(HS_GLOBAL const hs_contact* old_table, HS_GLOBAL hs_contact* new_table,
                                     int slot, int width) {
  hs_contact_rows r = hs_rows_begin(old_table, new_table, slot, width);
  while (r.count < width && r.new_row[r.count].key != HS_NO_CONTACT) ++r.count;
  return r;
}

HS_FN void hs_rows_end(hs_contact_rows* r) {
  if (r->count < r->width) r->new_row[r->count].key = HS_NO_CONTACT;
}

/* Last step's history of the contact with `key`, or a fresh one. A step
 * meets a particle's contacts in much the order the last one did, so the
 * search starts after the entry found last and wraps round: one probe per
 * contact, not a scan of the row (a large particle's holds dozens). The
 * keys in a row are distinct, so where it starts changes only the cost. */
HS_FN hs_contact hs_history_of(hs_contact_rows* r, int key) {
  hs_contact c;
  c.key = key;
  c.shear = 0.0f;
  c.roll = 0.0f;
  int start = r->next_old; /* never past the row's end: an entry was found before it */
  int found = -1;
  /* The usual case, the contact met where the last step's order puts it
   * (what the first loop's first probe would find). */
  if (start < r->old_count && r->old_row[start].key == key) found = start;
  for (int k = start; k < r->old_count && found < 0; ++k) {
    int seen = r->old_row[k].key;
    if (seen == HS_NO_CONTACT) break;
    if (seen == key) found = k;
  }
  for (int k = 0; k < start && found < 0; ++k)
    if (r->old_row[k].key == key) found = k;
  if (found >= 0) {
    c.shear = r->old_row[found].shear;
    c.roll = r->old_row[found].roll;
    r->next_old = found + 1;
  }
  return c;
}

HS_FN void hs_history_record(hs_contact_rows* r, hs_contact c) {
  if (r->count < r->width) {
    r->new_row[r->count] = c;
    ++r->count;
  } else {
    r->overflow = 1;
  }
}

/* What one contact does to body i: the force (normal and tangential), the
 * tangential force's component along t = perp(n) = (-n.y, n.x), and the
 * rolling torque. The torque on i about its centre is
 * arm_i * tangential + rolling; a disk j on the other side gets
 * -force and the torque arm_j * tangential - rolling. */
typedef struct {
  hs_float2 force;
  float tangential;
  float rolling;
} hs_contact_load;

/* The spring law's contact, from the unit normal n (from i towards the
 * other side), the overlap (> 0), the relative velocity of the centres
 * v_rel (other minus i), the surfaces' rotation speed at the contact
 * surface_speed = omega_i r_i + omega_j r_j (so the contact point slides at
 * v_rel . t - surface_speed), the rolling rate omega_i - omega_j, the
 * rolling radius R*, the normal damping c, and the contact's history h, which
 * it advances by one step.
 *   normal:     k_n overlap - c v_n, v_n capped at overlap / dt (see
 *               hs_contact_force);
 *   tangential: k_t xi + c_t u, xi += u dt, capped at mu |F_n|; when capped
 *               the spring is cut back to the limit (sliding);
 *   rolling:    -k_r theta, theta += (omega_i - omega_j) dt, capped at
 *               mu_r R* |F_n| and cut back likewise (Ai et al. 2011's
 *               elastic-plastic spring, without its dashpot).
 * Swapping the two sides negates n, v_rel and t exactly and keeps
 * surface_speed, so both sides keep the same shear, opposite rolls, and
 * opposite forces to the last bit. */
HS_FN hs_contact_load hs_spring_contact(hs_float2 n, float overlap, hs_float2 v_rel, float surface_speed,
                                        float roll_rate, float rolling_radius, float damping, hs_contact_law law,
                                        hs_contact* h) {
  float v_n = v_rel.x * n.x + v_rel.y * n.y;
  float v_cap = overlap * law.inv_dt;
  float v_damped = v_n > v_cap ? v_cap : (v_n < -v_cap ? -v_cap : v_n);
  float repulsion = law.stiffness * overlap - damping * v_damped;
  float normal_load = repulsion < 0.0f ? -repulsion : repulsion;
  hs_float2 t = hs_make_float2(-n.y, n.x);
  float u = (v_rel.x * t.x + v_rel.y * t.y) - surface_speed;
  float tangential = 0.0f;
  float shear = 0.0f;
  if (law.friction > 0.0f) {
    float c_t = damping * law.tangential_damping;
    float limit = law.friction * normal_load;
    shear = h->shear + u * law.dt;
    tangential = law.tangential_stiffness * shear + c_t * u;
    if (tangential > limit || tangential < -limit) {
      tangential = tangential > 0.0f ? limit : -limit;
      shear = law.tangential_stiffness > 0.0f ? (tangential - c_t * u) / law.tangential_stiffness : 0.0f;
    }
  }
  h->shear = shear;
  float rolling = 0.0f;
  float roll = 0.0f;
  if (law.rolling_friction > 0.0f) {
    float k_r = law.rolling_stiffness * rolling_radius * rolling_radius;
    float limit = law.rolling_friction * rolling_radius * normal_load;
    roll = h->roll + roll_rate * law.dt;
    rolling = -k_r * roll;
    if (rolling > limit || rolling < -limit) {
      rolling = rolling > 0.0f ? limit : -limit;
      roll = -rolling / k_r;
    }
  }
  h->roll = roll;
  hs_contact_load load;
  load.force = n * (-repulsion) + t * tangential;
  load.tangential = tangential;
  load.rolling = rolling;
  return load;
}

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

/* Whether two centres d apart are within a reach whose square is reach2,
 * coincident ones included: what a neighbour list keeps, a pair that may
 * touch before the next rebuild (hs_touching leaves two disks on one
 * centre out until they part). */
HS_FN int hs_within(hs_float2 d, float reach2) {
  return d.x * d.x + d.y * d.y < reach2;
}

/* Damping coefficient of a pair: c = 2 zeta sqrt(k m_eff) + offset, from
 * two_zeta_sqrt_k = 2 zeta sqrt(k), the inverse masses (0 for a wall) and the
 * time-step calibration offset (docs/physics.md), so that a binary collision
 * rebounds with the material's restitution. */
HS_FN float hs_pair_damping(float two_zeta_sqrt_k, float offset, float inv_mass_i, float inv_mass_j) {
  return two_zeta_sqrt_k * hs_sqrt(1.0f / (inv_mass_i + inv_mass_j)) + offset;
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

/* What disk i gathers over its contacts in one step: the force, the torque
 * about its centre, and its rows of the contact tables (unused by the
 * viscous law). Every path adds the same contacts in the same order. */
typedef struct {
  hs_float2 force;
  float torque;
  hs_contact_rows rows;
} hs_disk_sum;

HS_FN hs_disk_sum hs_disk_sum_begin(HS_GLOBAL const hs_contact* old_table, HS_GLOBAL hs_contact* new_table, int slot,
                                    int width) {
  hs_disk_sum sum;
  sum.force = hs_make_float2(0.0f, 0.0f);
  sum.torque = 0.0f;
  sum.rows = hs_rows_begin(old_table, new_table, slot, width);
  return sum;
}

/* Adds one touching contact of disk i (unit normal n towards the other side,
 * overlap, v_rel = the other side's velocity at the contact minus i's
 * centre's, i's arm and spin, the other side's surface speed omega_j r_j
 * (0 for walls and shapes, whose rotation is in v_rel) and spin, the rolling
 * radius R*, the damping c) under the scene's law, with key `key` in i's
 * table. Returns the contact's load, for the other side's reaction. */
HS_FN hs_contact_load hs_add_contact(hs_disk_sum* sum, int key, hs_float2 n, float overlap, hs_float2 v_rel,
                                     float arm_i, float omega_i, float surface_j, float omega_j, float rolling_radius,
                                     float damping, hs_contact_law law) {
  hs_contact_load load;
  if (law.spring) {
    hs_contact h = hs_history_of(&sum->rows, key);
    load = hs_spring_contact(n, overlap, v_rel, omega_i * arm_i + surface_j, omega_i - omega_j, rolling_radius,
                             damping, law, &h);
    hs_history_record(&sum->rows, h);
    sum->torque += arm_i * load.tangential + load.rolling;
  } else {
    load.force = hs_normal_contact_force(n, overlap, v_rel, law.stiffness, damping, law.friction, law.inv_dt);
    load.tangential = 0.0f;
    load.rolling = 0.0f;
  }
  sum->force += load.force;
  return load;
}

/* A contact of disk i with disk j (d = x_j - x_i, v_rel = v_j - v_i), which
 * the caller found touching (hs_touching(d, r_i + r_j)). The torque it puts
 * on j is r_j * load.tangential - load.rolling. */
HS_FN hs_contact_load hs_add_disk_contact(hs_disk_sum* sum, int key, hs_float2 d, hs_float2 v_rel, float ri, float rj,
                                          float omega_i, float omega_j, float damping, hs_contact_law law) {
  float dist = hs_sqrt(d.x * d.x + d.y * d.y);
  float inv_dist = 1.0f / dist;
  hs_float2 n = d * inv_dist;
  float reach = ri + rj;
  return hs_add_contact(sum, key, n, reach - dist, v_rel, ri, omega_i, omega_j * rj, omega_j, ri * rj / reach,
                        damping, law);
}

/* Adds large particle j's contact to large particle i's sum when they touch:
 * the large-large term of every path (the reference, the pool and the gpu
 * mode's kernel), each calling it over its candidates j != i in ascending
 * order. */
HS_FN void hs_add_large_pair(hs_disk_sum* sum, hs_float2 xi, hs_float2 vi, float ri, float omega_i, float inv_mass_i,
                             int j, hs_float2 xj, hs_float2 vj, float rj, float omega_j, float inv_mass_j,
                             float two_zeta_sqrt_k, float damping_offset, hs_contact_law law) {
  hs_float2 d = xj - xi;
  if (!hs_touching(d, ri + rj)) return;
  float c = hs_pair_damping(two_zeta_sqrt_k, damping_offset, inv_mass_i, inv_mass_j);
  hs_add_disk_contact(sum, HS_KEY_LARGE + j, d, vj - vi, ri, rj, omega_i, omega_j, c, law);
}

/* Adds wall w's contact with a disk (position p, velocity v, radius r, spin
 * omega) when they touch. Most disks are far from most walls: the distance
 * to the wall's line, which is no more than the distance to the segment,
 * rules them out first. */
HS_FN void hs_add_wall_contact(hs_disk_sum* sum, int index, hs_wall w, hs_float2 p, hs_float2 v, float radius,
                               float omega, float damping, hs_contact_law law) {
  float cross = (w.bx - w.ax) * (p.y - w.ay) - (w.by - w.ay) * (p.x - w.ax);
  if (cross * cross * w.inv_length2 >= radius * radius) return;
  hs_float2 q = hs_wall_closest_point(w, p);
  hs_float2 d = q - p;
  if (!hs_touching(d, radius)) return;
  float dist = hs_sqrt(d.x * d.x + d.y * d.y);
  float inv_dist = 1.0f / dist;
  hs_add_contact(sum, HS_KEY_WALL + index, d * inv_dist, radius - dist, hs_wall_velocity(w, q) - v, radius, omega,
                 0.0f, w.angular_velocity, radius, damping, law);
}

#endif /* HS_CL_CONTACT_H */
