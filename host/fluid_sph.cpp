#include "host/fluid_sph.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cl/fluid_sph.h"
#include "cl/integrate.h"
#include "host/errors.h"
#include "host/reference.h"

namespace hetsim {

SphConstants sph_constants(const Scene& scene) {
  const FluidMaterial& f = *scene.fluid;
  SphConstants c;
  c.h = f.smoothing * fluid_spacing(scene);
  if (f.pressure_stiffness) {
    c.stiffness = *f.pressure_stiffness;
  } else {
    const double speed = kSphSoundSpeedFactor * fluid_reference_speed(scene);
    if (!(speed > 0.0))
      throw SceneError(scene.source, "small.fluid.pressure_stiffness", "",
                       "missing, and nothing moves in this fluid scene (no gravity, no initial speed) to derive the "
                       "sound speed from; give pressure_stiffness (k = c^2, m^2/s^2)");
    c.stiffness = speed * speed;
  }
  c.sound_speed = std::sqrt(c.stiffness);
  c.near_stiffness = f.near_pressure_stiffness ? double(*f.near_pressure_stiffness) : kSphNearFraction * c.stiffness;
  c.viscosity_rate = f.viscosity * c.sound_speed / c.h;
  c.default_dt = kSphCourant * c.h / c.sound_speed;
  return c;
}

FluidSetup make_sph_setup(const Scene& scene, const PhysicsParams& physics) {
  FluidSetup setup = make_fluid_setup(scene, physics);
  const SphConstants c = sph_constants(scene);
  const double h = c.h;
  const double mass = fluid_particle_mass(scene);
  const double lattice = fluid_lattice_sum(scene.fluid->smoothing);
  hs_sph_params s{};
  s.rest_density = float(double(scene.fluid->rest_density) * lattice);
  s.stiffness = float(c.stiffness);
  s.near_stiffness = float(c.near_stiffness);
  s.grad2_scale = float(mass * 12.0 / (std::numbers::pi * h * h * h));
  s.grad3_scale = float(mass * 30.0 / (std::numbers::pi * h * h * h));
  s.max_move = scene.small_radius;
  setup.sph = s;
  // The near density's wall table follows the density's in the same
  // buffer (hs_sph_near_table), scaled alike: boundary fluid of mass m per
  // spacing^2 adds rho0 A3(q) = rho0' (A3 / lattice sum).
  const int size = setup.params.table_size;
  for (int k = 0; k <= size; ++k) {
    const double q = double(k) / size;
    setup.wall_table.push_back(float(fluid_half_plane_share(q, 3) / lattice));
    setup.wall_table.push_back(float(fluid_half_plane_slope(q, 3) / lattice));
  }
  // The wall contact keeps centres half a radius from the walls: the rest
  // lattice's first row, a radius off, has room to take the wall pressure.
  setup.params.wall_gap = kSphWallGap * scene.small_radius;
  // hs_fluid_xsph's coefficient: v + mu dt sum (m / rho0') (v_j - v_i) W.
  setup.params.viscosity = float(c.viscosity_rate * double(physics.dt));
  return setup;
}

FluidSetup make_solver_setup(const Scene& scene, const PhysicsParams& physics) {
  return scene.fluid && scene.fluid->solver == FluidSolver::sph ? make_sph_setup(scene, physics)
                                                                 : make_fluid_setup(scene, physics);
}

SphSolver::SphSolver(const Scene& scene, const PhysicsParams& physics) : setup_(make_sph_setup(scene, physics)) {}

unsigned int SphSolver::step(const SmallState& current, std::span<const hs_wall> walls,
                             const FluidDispatch& dispatch, SmallState& next, CellGrid& cells, StepProfile& profile) {
  const std::size_t n = current.position.size();
  hs_fluid_params p = setup_.params;
  p.count = int(n);
  p.wall_count = int(walls.size());
  const hs_sph_params s = *setup_.sph;
  const float* table = setup_.wall_table.data();
  density_.resize(n);
  near_density_.resize(n);
  wall_part_.resize(n);
  failure_.resize(n);
  next.position.resize(n);
  next.velocity.resize(n);
  next.id = current.id;
  {
    PhaseTimer t(profile, Phase::grid_build);
    dispatch.build_grid(p.grid, current.position, current.id, cells);
  }
  {
    PhaseTimer t(profile, Phase::fluid_density);
    dispatch.for_range(n, [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i)
        density_[i] = hs_sph_density(int(i), current.position.data(), cells.cell_of.data(), cells.cell_start.data(),
                                     cells.cell_count.data(), cells.cell_particles.data(), walls.data(), table, p,
                                     s, &near_density_[i]);
    });
  }
  {
    PhaseTimer t(profile, Phase::fluid_force);
    const float radius2 = s.max_move * s.max_move;
    dispatch.for_range(n, [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        const hs_float2 a = hs_sph_pressure_acceleration(
            int(i), current.position.data(), density_.data(), near_density_.data(), cells.cell_of.data(),
            cells.cell_start.data(), cells.cell_count.data(), cells.cell_particles.data(), walls.data(), table, p, s,
            &wall_part_[i]);
        hs_float2 x, contact;
        const hs_float2 v = hs_sph_advance(int(i), current.position.data(), current.velocity.data(), a,
                                           cells.cell_of.data(), cells.cell_start.data(), cells.cell_count.data(),
                                           cells.cell_particles.data(), walls.data(), table, p, &x, &contact);
        wall_part_[i] += contact;
        next.position[i] = x;
        next.velocity[i] = v;
        failure_[i] = hs_fluid_step_failure(x, v, current.position[i], unsigned(current.id[i]), radius2);
      }
    });
  }
  // The grid's order (ascending id within a cell), as PbfSolver's: the same
  // sum at any thread count and whatever the slots' order; the particles
  // outside the grid are in no cell and push no wall.
  double force[2] = {0.0, 0.0};
  for (const unsigned int i : cells.cell_particles) {
    force[0] += wall_part_[i].x;
    force[1] += wall_part_[i].y;
  }
  wall_force_ = {float(force[0] * p.mass), float(force[1] * p.mass)};
  unsigned int failure = HS_NO_FAILURE;  // the lowest code: the lowest id's
  for (const unsigned int f : failure_) failure = std::min(failure, f);
  return failure;
}

void SphSolver::relative_density(const SmallState& state, std::span<const hs_wall> walls,
                                 std::vector<float>& out) const {
  CellGrid cells;
  const hs_fluid_params p = fluid_pass_setup(setup_, state, walls, cells);
  out.resize(state.position.size());
  for (std::size_t i = 0; i < state.position.size(); ++i) {
    float near;
    out[i] = hs_sph_density(int(i), state.position.data(), cells.cell_of.data(), cells.cell_start.data(),
                            cells.cell_count.data(), cells.cell_particles.data(), walls.data(),
                            setup_.wall_table.data(), p, *setup_.sph, &near) /
             setup_.sph->rest_density;
  }
}

}  // namespace hetsim
