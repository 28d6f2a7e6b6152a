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
  hs_float2 n = d * inv_dist;                /* from i towards j */
  float overlap = reach - dist;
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

/* Force on a disk (position p, velocity v, radius r) from one wall. */
HS_FN hs_float2 hs_wall_force(hs_wall w, hs_float2 p, hs_float2 v, float radius, float stiffness,
                              float damping, float friction, float inv_dt) {
  hs_float2 q = hs_wall_closest_point(w, p);
  hs_float2 arm = q - hs_make_float2(w.pivot_x, w.pivot_y);
  hs_float2 wall_velocity =
      hs_make_float2(w.vx - w.angular_velocity * arm.y, w.vy + w.angular_velocity * arm.x);
  return hs_contact_force(q - p, wall_velocity - v, radius, stiffness, damping, friction, inv_dt);
}

/* ---- grid ---- */

/* Cell coordinate along one axis, or -1 outside the grid (and for NaN):
 * particles outside the domain are reported, never clamped into a border. */
HS_FN int hs_cell_coord(float x, float origin, float inv_cell_size, int n) {
  float f = (x - origin) * inv_cell_size;
  if (!(f >= 0.0f && f < (float)n)) return -1;
  int c = (int)hs_floor(f);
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
