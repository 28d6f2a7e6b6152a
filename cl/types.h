/* The structs shared by host and kernels: 4-byte scalars only, so the layout
 * is identical in C++ and OpenCL C; each size is checked in the C++ build. */
#ifndef HS_CL_TYPES_H
#define HS_CL_TYPES_H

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

/* The contact law every granular contact uses (cl/contact.h). 36 bytes. */
typedef struct {
  float stiffness;            /* k_n, N/m */
  float tangential_stiffness; /* k_t, N/m */
  float tangential_damping;   /* c_t / c_n */
  float friction;             /* mu */
  float rolling_friction;     /* mu_r (0: no rolling resistance) */
  float rolling_stiffness;    /* k_r / R*^2 = 2.25 mu_r^2 k_n (Ai et al. 2011) */
  float dt, inv_dt;
  int spring;                 /* 1: Cundall-Strack spring with history, disks rotate; 0: the viscous law */
} hs_contact_law;

/* One contact in its particle's contact table: the partner's key
 * (HS_KEY_*, cl/contact.h) and the contact's history. 12 bytes. */
typedef struct {
  int key;     /* HS_NO_CONTACT marks the end of a row */
  float shear; /* the tangential spring's elongation along t = perp(n), m */
  float roll;  /* the rolling spring's angle, rad */
} hs_contact;

/* Everything the small-particle kernels need for one step. 116 bytes. */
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
  float inv_inertia; /* 2 / (m r^2) */
  hs_contact_law law;
  /* Neighbour lists (cl/neighbours.h): a list holds the particles within
   * list_reach = 2 r + skin; it is rebuilt once a particle has moved
   * more than sqrt(list_drift2) since. list_reach 0: no lists. */
  float list_reach;
  float list_drift2;
} hs_small_params;

#define HS_MAX_POLYGON_VERTICES 8

/* One convex shape of a rigid body at the current time, in world space. A
 * polygon lists its vertices counter-clockwise with each edge's outward unit
 * normal; a circle has vertex_count 0, its centre in x[0], y[0] and its
 * radius. 192 bytes. */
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
 * value * scale is exact. 68 bytes. */
typedef struct {
  int shape_count;
  float stiffness;
  float friction;
  float inv_dt;
  float two_zeta_sqrt_k;
  float damping_offset;
  float force_scale;
  float torque_scale;
  hs_contact_law law;
} hs_body_params;

/* Cells first..last of one grid row: small particles in them may touch a
 * shape. The runs of a step are disjoint, so each small particle's body
 * forces are added by one work-item. 16 bytes. */
typedef struct {
  int row, first, last, pad;
} hs_cell_run;

/* Everything the large-particle kernels of the gpu mode need. 88 bytes. */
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
  int contacts_per_large; /* the width of a large particle's contact table */
  hs_contact_law law;
} hs_large_params;

/* Everything the fluid's passes need (cl/fluid.h). The grid's cells are at
 * least h wide; the large particles' grid (large_grid) has cells at least
 * 2 R_max + max(h, wall_gap) wide. 124 bytes. */
typedef struct {
  hs_grid grid;
  float h, inv_h;
  float w2_norm;          /* 6 / (pi h^2) */
  float w3_norm;          /* 10 / (pi h^2) */
  float grad_scale;       /* (m / rho0') 12 / (pi h^3): |(m / rho0') grad W_spiky2| = grad_scale (1 - r/h) */
  float mass;             /* of one particle, rho0 spacing^2 */
  float inv_rest_density; /* 1 / rho0', rho0' = rho0 times the rest lattice's kernel sum */
  float relaxation;       /* epsilon in lambda's denominator, 1/m^2 */
  float viscosity;        /* XSPH's c */
  float wall_gap;         /* the closest a centre comes to a wall: the radius */
  float max_correction;   /* the longest correction of one iteration */
  float dt, inv_dt;
  float gravity_x, gravity_y;
  int count;
  int wall_count;
  int table_size;         /* the boundary table holds table_size + 1 pairs */
  int iterations;
  hs_grid large_grid;     /* the large particles' grid (hs_fluid_large_cell) */
  float large_reach;      /* a large particle gathers over the fluid cells within R + large_reach */
  int large_count;        /* large particles coupled with the fluid (0: none) */
} hs_fluid_params;

/* The sph solver's constants beside its hs_fluid_params (cl/fluid_sph.h),
 * whose viscosity field holds mu dt there. 32 bytes. */
typedef struct {
  float rest_density;   /* rho0' = rho0 times the rest lattice's kernel sum, kg/m^2 */
  float stiffness;      /* k of P = k (rho - rho0'), m^2/s^2 */
  float near_stiffness; /* k_near of P_near = k_near rho_near, m^2/s^2 */
  float grad2_scale;    /* m 12 / (pi h^3): |m grad W_spiky2| = grad2_scale (1 - r/h) */
  float grad3_scale;    /* m 30 / (pi h^3): |m grad W_spiky3| = grad3_scale (1 - r/h)^2 */
  float max_move;       /* the longest step a particle may take: its radius */
  float pad0, pad1;
} hs_sph_params;

#ifndef __OPENCL_VERSION__
static_assert(sizeof(hs_wall) == 44, "hs_wall: 44 bytes, as in OpenCL C");
static_assert(sizeof(hs_grid) == 20, "hs_grid: 20 bytes, as in OpenCL C");
static_assert(sizeof(hs_contact_law) == 36, "hs_contact_law: 36 bytes, as in OpenCL C");
static_assert(sizeof(hs_contact) == 12, "hs_contact: 12 bytes, as in OpenCL C");
static_assert(sizeof(hs_small_params) == 116, "hs_small_params: 116 bytes, as in OpenCL C");
static_assert(sizeof(hs_body_shape) == 192, "hs_body_shape: 192 bytes, as in OpenCL C");
static_assert(sizeof(hs_body_params) == 68, "hs_body_params: 68 bytes, as in OpenCL C");
static_assert(sizeof(hs_cell_run) == 16, "hs_cell_run: 16 bytes, as in OpenCL C");
static_assert(sizeof(hs_large_params) == 88, "hs_large_params: 88 bytes, as in OpenCL C");
static_assert(sizeof(hs_fluid_params) == 124, "hs_fluid_params: 124 bytes, as in OpenCL C");
static_assert(sizeof(hs_sph_params) == 32, "hs_sph_params: 32 bytes, as in OpenCL C");
#endif

#endif /* HS_CL_TYPES_H */
