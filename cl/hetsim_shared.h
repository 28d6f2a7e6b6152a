/* Hetsim shared header: compiled both as C++ (the host reference, the CPU
 * paths) and as OpenCL C (the files in cl/, where it is inlined at build time), so the
 * structs and the contact math exist once and every kernel calls the very
 * same functions as its host reference.
 *
 * Rounding: both sides compile with floating-point contraction off and
 * correctly rounded division and square root, so the same inputs give the
 * same bits on the host and on a conforming device. */
#ifndef HETSIM_SHARED_H
#define HETSIM_SHARED_H

#ifdef __OPENCL_VERSION__
#pragma OPENCL FP_CONTRACT OFF
#define HS_FN inline
#define HS_GLOBAL __global
typedef float2 hs_float2;
#define hs_make_float2(x, y) ((float2)((x), (y)))
#define hs_sqrt(x) sqrt(x)
#define hs_floor(x) floor(x)
#define hs_isfinite(x) isfinite(x)
#else
#include <atomic>
#include <cmath>
#define HS_FN inline
#define HS_GLOBAL
struct hs_float2 {
  float x, y;
};
inline hs_float2 hs_make_float2(float x, float y) { return hs_float2{x, y}; }
inline hs_float2 operator+(hs_float2 a, hs_float2 b) { return {a.x + b.x, a.y + b.y}; }
inline hs_float2 operator-(hs_float2 a, hs_float2 b) { return {a.x - b.x, a.y - b.y}; }
inline hs_float2 operator-(hs_float2 a) { return {-a.x, -a.y}; }
inline hs_float2 operator*(hs_float2 a, float s) { return {a.x * s, a.y * s}; }
inline hs_float2& operator+=(hs_float2& a, hs_float2 b) { return a = a + b; }
inline hs_float2& operator-=(hs_float2& a, hs_float2 b) { return a = a - b; }
inline float hs_sqrt(float x) { return std::sqrt(x); }
inline float hs_floor(float x) { return std::floor(x); }
inline bool hs_isfinite(float x) { return std::isfinite(x); }
#endif

/* ---- data shared by host and kernels (4-byte scalars only, so the layout is
 * identical in C++ and OpenCL C) ---- */

/* One wall segment at the current time, with the rigid velocity of the group
 * it belongs to: v(p) = velocity + angular_velocity x (p - pivot).
 * 44 bytes. */
typedef struct {
  float ax, ay, bx, by; /* endpoints */
  float inv_length2;    /* 1 / |b - a|^2, precomputed on the host */
  float vx, vy;         /* translational velocity of the group */
  float angular_velocity;
  float pivot_x, pivot_y; /* current pivot, moving with the group */
  float pad;
} hs_wall;

/* Uniform grid over the domain; cell size is the small diameter so a small
 * particle meets only the particles in its 3x3 block of cells. 20 bytes. */
typedef struct {
  float origin_x, origin_y;
  float inv_cell_size;
  int nx, ny;
} hs_grid;

/* Everything the small-particle kernels need for one step. 72 bytes. */
typedef struct {
  hs_grid grid;
  float radius;
  float inv_mass;
  float stiffness;
  float damping_pair; /* c for a small-small contact */
  float damping_wall; /* c for a small-wall contact */
  float friction;
  float dt;
  float inv_dt;
  float gravity_x, gravity_y;
  int count;
  int wall_count;
  int pad;
} hs_small_params;

/* ---- contact model: linear spring-dashpot with Coulomb-limited tangential
 * damping (docs/physics.md) ---- */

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

/* Closest point of a wall segment to p. */
HS_FN hs_float2 hs_wall_closest_point(hs_wall w, hs_float2 p) {
  float ex = w.bx - w.ax, ey = w.by - w.ay;
  float t = ((p.x - w.ax) * ex + (p.y - w.ay) * ey) * w.inv_length2;
  t = t < 0.0f ? 0.0f : (t > 1.0f ? 1.0f : t);
  return hs_make_float2(w.ax + t * ex, w.ay + t * ey);
}

/* Force on a disk (position p, velocity v, radius r) from one wall. Most
 * disks are far from most walls: the distance to the wall's line, which is
 * no more than the distance to the segment, rules them out first. */
HS_FN hs_float2 hs_wall_force(hs_wall w, hs_float2 p, hs_float2 v, float radius, float stiffness,
                              float damping, float friction, float inv_dt) {
  float cross = (w.bx - w.ax) * (p.y - w.ay) - (w.by - w.ay) * (p.x - w.ax);
  if (cross * cross * w.inv_length2 >= radius * radius) return hs_make_float2(0.0f, 0.0f);
  hs_float2 q = hs_wall_closest_point(w, p);
  hs_float2 arm = q - hs_make_float2(w.pivot_x, w.pivot_y);
  hs_float2 wall_velocity =
      hs_make_float2(w.vx - w.angular_velocity * arm.y, w.vy + w.angular_velocity * arm.x);
  return hs_contact_force(q - p, wall_velocity - v, radius, stiffness, damping, friction, inv_dt);
}

/* ---- rigid bodies (Box2D's side; docs/physics.md, "Rigid bodies") ---- */

#define HS_MAX_POLYGON_VERTICES 8

/* One convex shape of a rigid body at the current time, in world space. A
 * polygon lists its vertices counter-clockwise with each edge's outward unit
 * normal; a circle has vertex_count 0, its centre in x[0], y[0] and its
 * radius. 160 bytes. */
typedef struct {
  float x[HS_MAX_POLYGON_VERTICES], y[HS_MAX_POLYGON_VERTICES];
  float normal_x[HS_MAX_POLYGON_VERTICES], normal_y[HS_MAX_POLYGON_VERTICES];
  float radius;
  float min_x, min_y, max_x, max_y; /* bounding box of the shape */
  float centre_x, centre_y;         /* the body's centre of mass */
  float vx, vy, angular_velocity;   /* the body's velocity at its centre of mass */
  float inv_mass;                   /* the body's, for the damping's effective mass; 0 if kinematic */
  int body;                         /* index of its reaction sums; -1: none (kinematic) */
  int vertex_count;
  int pad[3];
} hs_body_shape;

/* What the body contacts need besides the shapes. Reactions are summed as
 * 64-bit fixed-point integers (value * scale, truncated), because integer
 * addition does not depend on the order: the sums are the same bits whatever
 * the thread count or the array order. The scales are powers of two, so
 * value * scale is exact. 32 bytes. */
typedef struct {
  int shape_count;
  float stiffness;
  float friction;
  float inv_dt;
  float two_zeta_sqrt_k;
  float damping_offset;
  float force_scale;
  float torque_scale;
} hs_body_params;

/* Cells first..last of one grid row: small particles in them may touch a
 * shape. The runs of a step are disjoint, so each small particle's body
 * forces are added by one work-item. 16 bytes. */
typedef struct {
  int row, first, last, pad;
} hs_cell_run;

#ifdef __OPENCL_VERSION__
typedef long hs_long;
typedef ulong hs_ulong;
#define HS_ATOMIC_ADD_U32(p, v) atomic_add((p), (v))
#else
typedef long long hs_long;
typedef unsigned long long hs_ulong;
#define HS_ATOMIC_ADD_U32(p, v) std::atomic_ref<unsigned int>(*(p)).fetch_add((v), std::memory_order_relaxed)
#endif

/* sum[0..1] is a two's-complement 64-bit integer, low word first; adds
 * `value` to it with 32-bit atomics only (no int64 atomics extension needed):
 * each add's carry out of the low word follows from the low word it saw. */
HS_FN void hs_fixed_add(HS_GLOBAL unsigned int* sum, hs_long value) {
  unsigned int lo = (unsigned int)value;
  unsigned int hi = (unsigned int)((hs_ulong)value >> 32);
  unsigned int old = HS_ATOMIC_ADD_U32(&sum[0], lo);
  unsigned int carry = (unsigned int)(old + lo) < old ? 1u : 0u;
  if (hi + carry != 0u) HS_ATOMIC_ADD_U32(&sum[1], hi + carry);
}

/* Words per rigid body in the reaction sums: force x, force y and torque,
 * each a 64-bit fixed-point integer of two words (hs_fixed_add). */
#define HS_BODY_SUM_WORDS 6

/* Contact of a disk (centre p, radius r) with a shape: the unit normal n
 * from p into the shape and the signed separation of p from the shape's
 * surface (negative inside a polygon). Returns 0 when they do not touch.
 * Polygons follow Box2D's circle-polygon test: the edge of greatest
 * separation, then its face or one of its two vertices. */
HS_FN int hs_shape_contact(HS_GLOBAL const hs_body_shape* s, hs_float2 p, float r, hs_float2* n, float* separation) {
  if (s->vertex_count == 0) {
    hs_float2 d = hs_make_float2(s->x[0] - p.x, s->y[0] - p.y);
    float reach = r + s->radius;
    if (!hs_touching(d, reach)) return 0;
    float dist = hs_sqrt(d.x * d.x + d.y * d.y);
    *n = d * (1.0f / dist);
    *separation = dist - s->radius;
    return 1;
  }
  int best_edge = 0;
  float best = -3.0e38f;
  for (int e = 0; e < s->vertex_count; ++e) {
    float sep = s->normal_x[e] * (p.x - s->x[e]) + s->normal_y[e] * (p.y - s->y[e]);
    if (sep > best) {
      best = sep;
      best_edge = e;
    }
  }
  if (best >= r) return 0;
  hs_float2 face_normal = hs_make_float2(s->normal_x[best_edge], s->normal_y[best_edge]);
  if (best <= 0.0f) { /* centre inside: out through the nearest face */
    *n = -face_normal;
    *separation = best;
    return 1;
  }
  int next = best_edge + 1 < s->vertex_count ? best_edge + 1 : 0;
  hs_float2 v1 = hs_make_float2(s->x[best_edge], s->y[best_edge]);
  hs_float2 v2 = hs_make_float2(s->x[next], s->y[next]);
  hs_float2 q;
  hs_float2 e12 = v2 - v1;
  hs_float2 p1 = p - v1, p2 = p - v2;
  if (p1.x * e12.x + p1.y * e12.y <= 0.0f) q = v1;
  else if (-(p2.x * e12.x + p2.y * e12.y) <= 0.0f) q = v2;
  else {
    *n = -face_normal;
    *separation = best;
    return 1;
  }
  hs_float2 d = q - p;
  if (!hs_touching(d, r)) return 0;
  float dist = hs_sqrt(d.x * d.x + d.y * d.y);
  *n = d * (1.0f / dist);
  *separation = dist;
  return 1;
}

/* `force` plus the forces on a disk (position p, velocity v, radius r,
 * inverse mass inv_mass) from every shape, in shape order. Each contact's
 * reaction, the force and its torque about the body's centre of mass, is
 * added to body_sums[HS_BODY_SUM_WORDS * body + {0, 2, 4}] (each two
 * words, see hs_fixed_add). With no shape touching, `force` comes back unchanged. */
HS_FN hs_float2 hs_add_body_forces(hs_float2 force, hs_float2 p, hs_float2 v, float r, float inv_mass,
                                   HS_GLOBAL const hs_body_shape* shapes, hs_body_params bp,
                                   HS_GLOBAL unsigned int* body_sums) {
  for (int k = 0; k < bp.shape_count; ++k) {
    HS_GLOBAL const hs_body_shape* s = &shapes[k];
    if (p.x + r <= s->min_x || p.x - r >= s->max_x || p.y + r <= s->min_y || p.y - r >= s->max_y) continue;
    hs_float2 n;
    float separation;
    if (!hs_shape_contact(s, p, r, &n, &separation)) continue;
    hs_float2 q = p + n * separation; /* the contact point, on the shape's surface */
    hs_float2 arm = q - hs_make_float2(s->centre_x, s->centre_y);
    hs_float2 body_velocity =
        hs_make_float2(s->vx - s->angular_velocity * arm.y, s->vy + s->angular_velocity * arm.x);
    float damping = hs_pair_damping(bp.two_zeta_sqrt_k, bp.damping_offset, inv_mass, s->inv_mass);
    hs_float2 f = hs_normal_contact_force(n, r - separation, body_velocity - v, bp.stiffness, damping,
                                          bp.friction, bp.inv_dt);
    force += f;
    if (s->body < 0) continue; /* a kinematic shape (the demo's pointer) takes no reaction */
    float torque = arm.y * f.x - arm.x * f.y; /* arm x (-f) */
    HS_GLOBAL unsigned int* sum = body_sums + HS_BODY_SUM_WORDS * s->body;
    hs_fixed_add(sum, (hs_long)(-f.x * bp.force_scale));
    hs_fixed_add(sum + 2, (hs_long)(-f.y * bp.force_scale));
    hs_fixed_add(sum + 4, (hs_long)(torque * bp.torque_scale));
  }
  return force;
}

/* ---- grid ---- */

/* Cell coordinate along one axis, or -1 outside the grid (and for NaN):
 * particles outside the domain are reported, never clamped into a border.
 * f >= 0 here, where truncation is the floor (and needs no libm call). */
HS_FN int hs_cell_coord(float x, float origin, float inv_cell_size, int n) {
  float f = (x - origin) * inv_cell_size;
  if (!(f >= 0.0f && f < (float)n)) return -1;
  int c = (int)f;
  return c < n ? c : -1;
}

/* Linear cell index (row-major, y major), or -1 outside the grid. */
HS_FN int hs_cell_index(hs_grid g, hs_float2 p) {
  int cx = hs_cell_coord(p.x, g.origin_x, g.inv_cell_size, g.nx);
  int cy = hs_cell_coord(p.y, g.origin_y, g.inv_cell_size, g.ny);
  return (cx < 0 || cy < 0) ? -1 : cy * g.nx + cx;
}

/* First and last cell along one axis under [lo, hi], clipped to the grid.
 * Clamped in float first (NaN counts as below), so a far-away particle
 * cannot overflow the int conversion. */
HS_FN void hs_cell_span(float lo, float hi, float origin, float inv_cell, int cells, int* first, int* last) {
  float a = hs_floor((lo - origin) * inv_cell);
  float b = hs_floor((hi - origin) * inv_cell);
  a = a > -1.0f ? a : -1.0f;
  a = a < (float)cells ? a : (float)cells;
  b = b > -1.0f ? b : -1.0f;
  b = b < (float)cells ? b : (float)cells;
  *first = (int)a < 0 ? 0 : (int)a;
  *last = (int)b > cells - 1 ? cells - 1 : (int)b;
}

/* Everything the large-particle kernels of the gpu mode need. 48 bytes. */
typedef struct {
  int count;
  int small_count;
  float small_radius;
  float stiffness;
  float friction;
  float dt;
  float inv_dt;
  float two_zeta_sqrt_k;
  float damping_offset;
  float gravity_x, gravity_y;
  int wall_count;
} hs_large_params;

/* ---- small particles: the per-particle gather ---- */

/* Force on small particle i from the small particles in its 3x3 block of
 * cells, visited row by row and, within a cell, in the cell's stored order
 * (ascending particle index on every back end), then from every wall in
 * order. The three cells of a row are consecutive in the cell order, so
 * their particles form one contiguous run of cell_particles. Each particle
 * sums only its own force: no atomics, and the summation order is fixed, so
 * the result does not depend on scheduling. */
HS_FN hs_float2 hs_small_force(int i, HS_GLOBAL const hs_float2* position,
                               HS_GLOBAL const hs_float2* velocity, HS_GLOBAL const int* cell_of,
                               HS_GLOBAL const unsigned int* cell_start, HS_GLOBAL const unsigned int* cell_count,
                               HS_GLOBAL const unsigned int* cell_particles, HS_GLOBAL const hs_wall* walls,
                               hs_small_params p) {
  hs_float2 xi = position[i];
  hs_float2 vi = velocity[i];
  hs_float2 force = hs_make_float2(0.0f, 0.0f);
  float reach = p.radius + p.radius;
  int cell = cell_of[i];
  if (cell >= 0) {
    int cx = cell % p.grid.nx;
    int cy = cell / p.grid.nx;
    int x0 = cx > 0 ? cx - 1 : 0;
    int x1 = cx + 1 < p.grid.nx ? cx + 1 : p.grid.nx - 1;
    for (int y = cy - 1; y <= cy + 1; ++y) {
      if (y < 0 || y >= p.grid.ny) continue;
      int row = y * p.grid.nx;
      unsigned int begin = cell_start[row + x0];
      unsigned int end = cell_start[row + x1] + cell_count[row + x1];
      for (unsigned int s = begin; s < end; ++s) {
        int j = (int)cell_particles[s];
        if (j == i) continue;
        force += hs_contact_force(position[j] - xi, velocity[j] - vi, reach, p.stiffness, p.damping_pair,
                                  p.friction, p.inv_dt);
      }
    }
  }
  for (int w = 0; w < p.wall_count; ++w) {
    force += hs_wall_force(walls[w], xi, vi, p.radius, p.stiffness, p.damping_wall, p.friction,
                           p.inv_dt);
  }
  return force;
}

/* ---- integration: symplectic Euler ---- */

/* Status of one integrated particle, checked on the host after each step. */
#define HS_STEP_OK 0
#define HS_STEP_NON_FINITE 1
#define HS_STEP_TOO_FAST 2 /* moved farther than its radius in one step */

/* A step's failure report: the minimum over failing particles of
 * hs_failure(id, code), so the lowest id wins; HS_NO_FAILURE when none. */
#define HS_FAILURE_CODES 4u
#define HS_NO_FAILURE 0xffffffffu
HS_FN unsigned int hs_failure(unsigned int id, int code) { return id * HS_FAILURE_CODES + (unsigned int)code; }
HS_FN int hs_failure_id(unsigned int failure) { return (int)(failure / HS_FAILURE_CODES); }
HS_FN int hs_failure_code(unsigned int failure) { return (int)(failure % HS_FAILURE_CODES); }

HS_FN int hs_integrate(hs_float2* position, hs_float2* velocity, hs_float2 force, float inv_mass,
                       hs_float2 gravity, float dt, float radius) {
  hs_float2 acceleration = force * inv_mass + gravity;
  hs_float2 v = *velocity + acceleration * dt;
  hs_float2 step = v * dt;
  *velocity = v;
  *position = *position + step;
  if (!(hs_isfinite(position->x) && hs_isfinite(position->y) && hs_isfinite(v.x) &&
        hs_isfinite(v.y)))
    return HS_STEP_NON_FINITE;
  if (step.x * step.x + step.y * step.y > radius * radius) return HS_STEP_TOO_FAST;
  return HS_STEP_OK;
}

#endif /* HETSIM_SHARED_H */
