// The fluid material on the host: its derived parameters (the particle mass,
// the default step, the grid, the walls' boundary table) and one step of
// position-based fluids (docs/physics.md, "The fluid") over the shared
// per-particle passes of cl/fluid.h. The step's loops go through a
// FluidDispatch: the reference runs them serially, the cpu mode on the pool.
// Each particle's result depends only on its own index, so both give the
// same bits whatever the thread count.
#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "cl/platform.h"
#include "cl/types.h"
#include "host/physics.h"
#include "host/state.h"
#include "host/step_profile.h"

namespace hetsim {

// The fluid's particles fill a square lattice at spacing 2 r.
inline double fluid_spacing(const Scene& scene) { return 2.0 * double(scene.small_radius); }

// Sum of W_spiky2 over a square lattice of unit spacing, self included, for
// h = smoothing spacings, times the spacing^2: 1 for a continuum.
double fluid_lattice_sum(double smoothing);

// The particle mass that makes a lattice at the spacing rest dense:
// m = rho0 spacing^2. The solver's density constraint is relative to the
// lattice's kernel sum, rho0 fluid_lattice_sum (docs/physics.md).
double fluid_particle_mass(const Scene& scene);

// The speed of a fall over the domain's extent along gravity, or of the
// fastest initial particle where that is more; 0 when neither gives one.
double fluid_reference_speed(const Scene& scene);
// The default step: kFluidCourant spacings at fluid_reference_speed; 0 when
// there is no speed.
inline constexpr double kFluidCourant = 0.2;
double fluid_default_dt(const Scene& scene);

// The share of the kernel a half-plane covers at distance q h, A(q), and its
// derivative dA/dq (docs/physics.md), by quadrature in double: of W_spiky2
// (power 2), or of W_spiky3 (power 3, the sph solver's near density).
double fluid_half_plane_share(double q, int power = 2);
double fluid_half_plane_slope(double q, int power = 2);
// The same for a solid disk of radius rho h at distance q h from its
// surface (rho = infinity: the half-plane); the slope by central
// differences.
double fluid_disk_share(double q, double rho);
double fluid_disk_slope(double q, double rho);

struct FluidSetup {
  hs_fluid_params params{};  // count, wall_count and large_count are set per step
  std::vector<float> wall_table;
  std::vector<float> disk_table;  // the large particles' share (cl/fluid.h)
  // The sph solver's constants (make_sph_setup, host/fluid_sph.h); empty: pbf.
  std::optional<hs_sph_params> sph;
};
// Throws SceneError (field "domain") when the fluid grid would be too large.
FluidSetup make_fluid_setup(const Scene& scene, const PhysicsParams& physics);

// The large particles' grid (params.large_grid) of their positions at the
// step's start: per cell, the start and count of its run of cell_index,
// the large indices in cell order, ascending within a cell. Built serially
// on the host in every mode (a few hundred particles).
struct LargeGrid {
  std::vector<unsigned int> cell_start, cell_count, cell_index;
};
void build_large_grid(const hs_grid& grid, std::span<const hs_float2> centre, LargeGrid& out);

// The fluid's force on each large particle from one step's reaction sums
// (hs_fluid_large_reaction per iteration k at reaction[k * L + l], then
// hs_fluid_large_drag at k = iterations): minus m dx / dt^2 minus m dv / dt,
// the iterations summed in double in their order. Every mode finishes the
// device's or the host's sums with it.
void fluid_large_forces(std::span<const hs_float2> reaction, std::size_t large_count, const hs_fluid_params& p,
                        std::vector<hs_float2>& force);

// How the step's loops run: for_range(n, body) calls body(begin, end) over
// disjoint ranges covering [0, n); build_grid fills `cells` for the positions.
struct FluidDispatch {
  std::function<void(std::size_t, const std::function<void(std::size_t, std::size_t)>&)> for_range;
  std::function<void(const hs_grid&, std::span<const hs_float2>, std::span<const std::int32_t>, CellGrid&)>
      build_grid;
};
FluidDispatch serial_fluid_dispatch();

// The parameters of one pass over `state` (count and wall_count set) and
// the reference's grid of its positions in `cells`: for the solvers'
// diagnostics (relative_density).
hs_fluid_params fluid_pass_setup(const FluidSetup& setup, const SmallState& state, std::span<const hs_wall> walls,
                                 CellGrid& cells);

class PbfSolver {
 public:
  PbfSolver(const Scene& scene, const PhysicsParams& physics);

  // One step of the small particles from `current` into `next` (gravity,
  // iterations, walls, XSPH); `cells` receives the grid of the predicted
  // positions. Returns the failure code (HS_NO_FAILURE when all is well).
  // Its passes are timed into `profile` (integrate_small, grid_build and
  // the fluid's phases).
  unsigned int step(const SmallState& current, std::span<const hs_wall> walls, const FluidDispatch& dispatch,
                    SmallState& next, CellGrid& cells, StepProfile& profile);
  // The same step with the large particles (`large`, at their positions at
  // the step's start) as boundaries of the fluid (docs/physics.md,
  // "Coupling with large particles"); the fluid's force on each goes to
  // `large_force` (N per unit depth; the reactions of the fluid's pressure
  // and viscosity, each large particle gathering over the fluid grid's
  // cells within its reach in cell order, ascending id within a cell: the
  // same bits at any thread count and slot order).
  // With `bodies`, the rigid bodies' shapes are boundaries of the fluid
  // too (docs/physics.md, "Coupling with rigid bodies"): their reactions
  // are added to bodies.sums (fixed point: any thread count and slot order
  // gives the same bits).
  unsigned int step(const SmallState& current, const LargeState& large, std::span<const hs_wall> walls,
                    const FluidDispatch& dispatch, SmallState& next, CellGrid& cells, StepProfile& profile,
                    std::vector<hs_float2>& large_force, const BodyContacts& bodies = {});

  // The walls' push on the fluid in the last step: sum of m dx / dt^2 over
  // the walls' share of every correction (N, per unit depth), summed in the
  // grid's cell order (ascending id within a cell), whatever the slots.
  hs_float2 last_wall_force() const { return wall_force_; }
  // rho_i / rho0 of every slot of `state` (walls included; rho_i relative
  // to the rest lattice's kernel sum).
  void relative_density(const SmallState& state, std::span<const hs_wall> walls, std::vector<float>& out) const;
  const hs_fluid_params& params() const { return setup_.params; }

 private:
  FluidSetup setup_;
  std::vector<hs_float2> predicted_, corrected_, pushed_, velocity_;
  std::vector<float> lambda_, density_;
  std::vector<unsigned int> failure_;
  // The coupling's per-particle records: the cap's factor, the position
  // after the correction, whether a large particle pushed it; the large
  // grid; per iteration and large particle, the reaction sums.
  std::vector<float> cap_;
  std::vector<hs_float2> moved_;
  std::vector<int> disk_pushed_;
  LargeGrid large_grid_;
  std::vector<hs_float2> reaction_;
  hs_float2 wall_force_{0.0f, 0.0f};
};

}  // namespace hetsim
