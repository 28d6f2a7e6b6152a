// The fluid's force-based solver on the host: weakly compressible SPH
// (docs/physics.md, "The sph solver") over the shared per-particle
// functions of cl/fluid_sph.h, with PbfSolver's setup, tables, grid and
// dispatch (host/fluid_reference.h). One step is a grid build over the
// positions, a density pass and a force pass that also integrates
// (symplectic Euler); each particle's result depends only on its own index,
// so the reference (serial) and the cpu mode (the pool) give the same bits.
#pragma once

#include <span>
#include <vector>

#include "cl/types.h"
#include "host/fluid_reference.h"
#include "host/physics.h"
#include "host/state.h"
#include "host/step_profile.h"

namespace hetsim {

// The numerical sound speed is kSphSoundSpeedFactor times
// fluid_reference_speed (Mach 0.1: density errors near 1 %); the default
// step is kSphCourant h / c (h the kernel's support); k_near defaults to
// kSphNearFraction k.
inline constexpr double kSphSoundSpeedFactor = 10.0;
inline constexpr double kSphCourant = 0.25;
inline constexpr double kSphNearFraction = 0.005;
// The closest a centre comes to a wall, in radii (pbf: 1).
inline constexpr float kSphWallGap = 0.5f;

struct SphConstants {
  double sound_speed = 0.0;     // c = sqrt(k), m/s
  double stiffness = 0.0;       // k, m^2/s^2
  double near_stiffness = 0.0;  // k_near, m^2/s^2
  double viscosity_rate = 0.0;  // mu = alpha c / h, 1/s
  double h = 0.0;               // the kernel's support, m
  double default_dt = 0.0;      // kSphCourant h / c
};
// Throws SceneError (field small.fluid.pressure_stiffness) when k is not
// given and nothing moves in the scene to derive it from.
SphConstants sph_constants(const Scene& scene);

// make_fluid_setup with the sph constants (setup.sph) and the viscosity as
// hs_fluid_xsph's coefficient mu dt.
FluidSetup make_sph_setup(const Scene& scene, const PhysicsParams& physics);
// The setup of the scene's solver: make_sph_setup or make_fluid_setup.
FluidSetup make_solver_setup(const Scene& scene, const PhysicsParams& physics);

class SphSolver {
 public:
  SphSolver(const Scene& scene, const PhysicsParams& physics);

  // One step of the small particles from `current` into `next`; `cells`
  // receives the grid of the current positions. Returns the failure code
  // (HS_NO_FAILURE when all is well). Timed into `profile` (grid_build,
  // fluid_density, fluid_force).
  unsigned int step(const SmallState& current, std::span<const hs_wall> walls, const FluidDispatch& dispatch,
                    SmallState& next, CellGrid& cells, StepProfile& profile);

  // The walls' push on the fluid in the last step: sum of m a over the
  // walls' part of every particle's acceleration, their pressure and their
  // contact (N, per unit depth).
  hs_float2 last_wall_force() const { return wall_force_; }
  // rho_i / rho0' of every slot of `state` (walls included).
  void relative_density(const SmallState& state, std::span<const hs_wall> walls, std::vector<float>& out) const;
  const hs_fluid_params& params() const { return setup_.params; }
  const hs_sph_params& sph() const { return *setup_.sph; }

 private:
  FluidSetup setup_;
  std::vector<float> density_, near_density_;
  std::vector<hs_float2> wall_part_;
  std::vector<unsigned int> failure_;
  hs_float2 wall_force_{0.0f, 0.0f};
};

}  // namespace hetsim
