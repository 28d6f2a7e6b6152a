// Derived physical parameters: masses, damping coefficients from the
// restitution, the time step and its stability limit (docs/physics.md), and
// the walls' state at a given time.
#pragma once

#include <string>
#include <vector>

#include "cl/platform.h"
#include "cl/types.h"
#include "host/scene.h"

namespace hetsim {

struct PhysicsParams {
  float dt = 0.0f;            // the step used
  float inv_dt = 0.0f;
  float dt_limit = 0.0f;      // symplectic-Euler stability bound of the stiffest contact
  float contact_time = 0.0f;  // pi * sqrt(m_eff / k) of the lightest pair
  float damping_ratio = 0.0f; // zeta, from the restitution
  float two_zeta_sqrt_k = 0.0f;
  float damping_offset = 0.0f;  // time-step calibration added to every pair's c
  float stiffness = 0.0f;
  float friction = 0.0f;
  hs_float2 gravity{0.0f, 0.0f};
  hs_contact_law law{};  // every granular contact's (cl/contact.h)

  float small_radius = 0.0f;
  bool small_fluid = false;  // the small particles are a fluid (scene.fluid)
  // The grains' neighbour-list skin, m (0: no lists): the scene's, else the
  // default; the cpu mode uses lists only where the scene asks (given).
  float neighbour_skin = 0.0f;
  bool neighbour_skin_given = false;
  float small_mass = 0.0f;
  float small_inv_mass = 0.0f;
  float small_inv_inertia = 0.0f;  // 2 / (m r^2)
  float damping_small_pair = 0.0f;  // c of a small-small contact
  float damping_small_wall = 0.0f;  // c of a small-wall contact

  std::vector<float> large_mass, large_inv_mass;
  std::vector<float> large_inv_inertia;  // 2 / (m r^2)
  int contacts_per_large = 0;            // the width of a large particle's contact table
  std::vector<float> damping_large_small;  // per large particle: c against a small one
  std::vector<float> damping_large_wall;   // per large particle: c against a wall
};

// The default step is this fraction of the lightest pair's contact time.
inline constexpr float kDefaultStepsPerContact = 50.0f;

// The contact law of a material, without its time step.
hs_contact_law contact_law(const Material& material);
// How many contacts a large particle's table holds: enough for a ring of
// the smallest disks around the largest, and one more ring, plus 8.
// Throws SceneError (field "large") past kMaxLargeContactTableWidth, or
// where all the tables together would exceed kMaxLargeContactEntries.
int large_contact_table_width(const Scene& scene);
inline constexpr int kMaxLargeContactTableWidth = 1 << 16;
inline constexpr long long kMaxLargeContactEntries = 1ll << 30;  // 12 GiB of 12-byte entries

// Throws SceneError (field "dt") when the given dt exceeds the stability
// limit, or when no dt is given and no contact can ever occur.
PhysicsParams derive_physics(const Scene& scene);

// zeta such that a linear spring-dashpot contact rebounds with restitution e.
double damping_ratio_for_restitution(double restitution);

// Restitution of a discrete head-on collision (unit mass and stiffness,
// symplectic Euler with the capped dashpot) at omega * dt, and the damping
// ratio that makes it equal to `restitution`. The collision is integrated
// step by step, ~pi / omega_dt steps, only down to kMinIntegratedOmegaDt
// (discrete_restitution throws std::invalid_argument below it); the
// calibration below it uses its first-order form, so both take bounded time
// for any omega * dt.
inline constexpr double kMinIntegratedOmegaDt = 1e-3;
double discrete_restitution(double damping_ratio, double omega_dt);
double calibrated_damping_ratio(double restitution, double omega_dt);

// Wall segments at time t, with each group's rigid velocity.
std::vector<hs_wall> walls_at(const Scene& scene, double t);

// Where a wall group's motion puts it at time t: its pivot (which the group
// rotates about), its angle, and their rates.
struct WallPose {
  double x, y, angle, vx, vy, omega;
};
WallPose wall_pose(const WallGroup& group, double t);
std::array<float, 2> wall_pivot(const WallGroup& group);  // in the scene's coordinates
// Appends the group's segments placed at `pose`.
void place_walls(const WallGroup& group, const WallPose& pose, std::vector<hs_wall>& walls);

// A grid of square cells over the scene's domain, with one spare cell past
// its max edges. Throws SceneError (field "domain") when it would exceed
// max_cells, naming the cells as `cells_named` ("grid cells of size ...").
hs_grid grid_over_domain(const Scene& scene, double cell, long long max_cells, const std::string& cells_named);

// The small-particle grid over the scene's domain (cell = small diameter).
// Throws SceneError (field "domain") when it would exceed max_cells.
hs_grid make_small_grid(const Scene& scene, long long max_cells = 1ll << 28);

hs_small_params small_params(const PhysicsParams& physics, const hs_grid& grid, int count,
                             int wall_count);

// The square of how far a particle may move from where the neighbour lists
// were built before they must be rebuilt: 0.45 of the skin (not 0.5, a
// margin far above rounding), so a pair closes by at most 0.9 skins.
inline float neighbour_list_drift2(const PhysicsParams& physics) {
  const float drift = 0.45f * physics.neighbour_skin;
  return drift * drift;
}

}  // namespace hetsim
