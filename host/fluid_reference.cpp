#include "host/fluid_reference.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "cl/fluid.h"
#include "cl/fluid_bodies.h"
#include "cl/grid.h"
#include "cl/integrate.h"
#include "host/errors.h"
#include "host/physics.h"
#include "host/reference.h"

namespace hetsim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kWallTableSize = 64;

// Composite Simpson's rule on [a, b] with an even number of intervals.
template <class F>
double simpson(F f, double a, double b, int intervals = 512) {
  if (!(b > a)) return 0.0;
  const double step = (b - a) / intervals;
  double sum = f(a) + f(b);
  for (int k = 1; k < intervals; ++k) sum += f(a + k * step) * (k % 2 ? 4.0 : 2.0);
  return sum * step / 3.0;
}

hs_grid make_fluid_grid(const Scene& scene, double h) {
  // Cells a hair wider than h, so float rounding of the inverse never makes
  // them narrower: a neighbour within h is always in the 3x3 block.
  const double cell = h * (1.0 + 1e-5);
  return grid_over_domain(scene, cell, 1ll << 28, "fluid grid cells of size h = " + std::to_string(h));
}

}  // namespace

double fluid_lattice_sum(double smoothing) {
  const int reach = int(std::ceil(smoothing));
  double sum = 0.0;
  for (int j = -reach; j <= reach; ++j)
    for (int i = -reach; i <= reach; ++i) {
      const double q = std::sqrt(double(i * i + j * j)) / smoothing;
      if (q < 1.0) sum += 6.0 / (kPi * smoothing * smoothing) * (1.0 - q) * (1.0 - q);
    }
  return sum;
}

double fluid_particle_mass(const Scene& scene) {
  const double d = fluid_spacing(scene);
  return double(scene.fluid->rest_density) * d * d;
}

double fluid_reference_speed(const Scene& scene) {
  const double gx = scene.gravity[0], gy = scene.gravity[1];
  const double g = std::sqrt(gx * gx + gy * gy);
  double speed = 0.0;
  if (g > 0.0) {
    const double extent = (double(scene.domain_max[0]) - scene.domain_min[0]) * std::abs(gx) / g +
                          (double(scene.domain_max[1]) - scene.domain_min[1]) * std::abs(gy) / g;
    speed = std::sqrt(2.0 * g * extent);
  }
  for (const SmallParticle& p : scene.small) speed = std::max(speed, std::sqrt(double(p.vx) * p.vx + double(p.vy) * p.vy));
  return speed;
}

double fluid_default_dt(const Scene& scene) {
  const double speed = fluid_reference_speed(scene);
  return speed > 0.0 ? kFluidCourant * fluid_spacing(scene) / speed : 0.0;
}

// A(q) = (12/pi) int_q^1 (1 - u)^2 u acos(q/u) du: the arc of radius u h
// beyond the line at distance q h subtends 2 acos(q/u). For W_spiky3
// (power 3): (20/pi) int_q^1 (1 - u)^3 u acos(q/u) du.
double fluid_half_plane_share(double q, int power) {
  if (q >= 1.0) return 0.0;
  q = std::max(q, 0.0);
  const double norm = power == 3 ? 20.0 / kPi : 12.0 / kPi;
  return norm * simpson([q, power](double u) {
    const double t = 1.0 - u;
    return (power == 3 ? t * t * t : t * t) * u * std::acos(std::min(1.0, q / u));
  }, q, 1.0);
}

// dA/dq = -(12/pi) int_0^sqrt(1 - q^2) (1 - sqrt(q^2 + t^2))^2 dt (u^2 = q^2 + t^2);
// power 3: -(20/pi) int (1 - u)^3 dt.
double fluid_half_plane_slope(double q, int power) {
  if (q >= 1.0) return 0.0;
  q = std::max(q, 0.0);
  const double norm = power == 3 ? 20.0 / kPi : 12.0 / kPi;
  return -norm * simpson([q, power](double t) {
    const double w = 1.0 - std::sqrt(q * q + t * t);
    return power == 3 ? w * w * w : w * w;
  }, 0.0, std::sqrt(1.0 - q * q));
}

// A(q) for a disk of radius rho (in h) at distance D = rho + q from x: the
// arc of radius u inside it subtends 2 acos((u^2 + D^2 - rho^2) / (2 u D)).
double fluid_disk_share(double q, double rho) {
  if (q >= 1.0) return 0.0;
  q = std::max(q, 0.0);
  const double dist = rho + q;
  return 12.0 / kPi * simpson([&](double u) {
    if (u <= 0.0) return 0.0;
    const double c = std::clamp((u * u + dist * dist - rho * rho) / (2.0 * u * dist), -1.0, 1.0);
    return (1.0 - u) * (1.0 - u) * u * std::acos(c);
  }, q, 1.0);
}

double fluid_disk_slope(double q, double rho) {
  if (q >= 1.0) return 0.0;
  const double e = 1e-4;
  const double lo = std::max(q - e, 0.0), hi = std::min(q + e, 1.0);
  return (fluid_disk_share(hi, rho) - fluid_disk_share(lo, rho)) / (hi - lo);
}

FluidSetup make_fluid_setup(const Scene& scene, const PhysicsParams& physics) {
  const FluidMaterial& f = *scene.fluid;
  const double d = fluid_spacing(scene);
  const double h = f.smoothing * d;
  const double lattice = fluid_lattice_sum(f.smoothing);
  const double mass = fluid_particle_mass(scene);
  FluidSetup s;
  hs_fluid_params& p = s.params;
  p.grid = make_fluid_grid(scene, h);
  p.h = float(h);
  p.inv_h = float(1.0 / h);
  p.w2_norm = float(6.0 / (kPi * h * h));
  p.w3_norm = float(10.0 / (kPi * h * h));
  // The constraint's rest density is the kernel sum of the rest lattice,
  // rho0 times the lattice sum (at h = 2 spacings the sum reads 12 % above
  // the lattice's mass per area, rho0).
  const double kernel_rest_density = double(f.rest_density) * lattice;
  p.grad_scale = float(mass / kernel_rest_density * 12.0 / (kPi * h * h * h));
  p.mass = float(mass);
  p.inv_rest_density = float(1.0 / kernel_rest_density);
  p.relaxation = float(f.relaxation / (d * d));
  p.viscosity = f.viscosity;
  p.wall_gap = scene.small_radius;
  p.max_correction = 0.5f * scene.small_radius;
  p.dt = physics.dt;
  p.inv_dt = physics.inv_dt;
  p.gravity_x = physics.gravity.x;
  p.gravity_y = physics.gravity.y;
  p.table_size = kWallTableSize;
  p.iterations = f.iterations;
  // The large particles' grid: cells 2 R_max + max(h, gap) wide, so every
  // large particle that meets a fluid particle is in the 3x3 block of its
  // cell; a large particle gathers over the fluid cells within R + reach + h
  // (the margin covers the fluid's drift since its grid was built).
  float max_radius = 0.0f;
  for (const LargeParticle& l : scene.large) max_radius = std::max(max_radius, l.radius);
  const double reach = std::max(h, double(p.wall_gap));
  const double large_cell = (2.0 * max_radius + reach) * (1.0 + 1e-5);
  p.large_grid.origin_x = scene.domain_min[0];
  p.large_grid.origin_y = scene.domain_min[1];
  p.large_grid.inv_cell_size = float(1.0 / large_cell);
  // No more cells than the fluid's grid (its cells are narrower), at least one.
  p.large_grid.nx = std::max(1, int(std::floor((double(scene.domain_max[0]) - scene.domain_min[0]) / large_cell) + 1.0));
  p.large_grid.ny = std::max(1, int(std::floor((double(scene.domain_max[1]) - scene.domain_min[1]) / large_cell) + 1.0));
  p.large_reach = float(reach + h);
  // Behind a wall, boundary fluid as dense as the lattice: mass m per
  // spacing^2, a share A / lattice of the kernel rest density.
  for (int k = 0; k <= kWallTableSize; ++k) {
    const double q = double(k) / kWallTableSize;
    s.wall_table.push_back(float(fluid_half_plane_share(q) / lattice));
    s.wall_table.push_back(float(fluid_half_plane_slope(q) / lattice));
  }
  // Rows t = h / (R + h) = j / HS_FLUID_DISK_ROWS: the half-plane's row,
  // then disks of radius rho = (1 - t) / t smoothing radii (0 at t = 1).
  s.disk_table = s.wall_table;
  for (int j = 1; j <= HS_FLUID_DISK_ROWS; ++j) {
    const double t = double(j) / HS_FLUID_DISK_ROWS;
    const double rho = (1.0 - t) / t;
    for (int k = 0; k <= kWallTableSize; ++k) {
      const double q = double(k) / kWallTableSize;
      s.disk_table.push_back(float(fluid_disk_share(q, rho) / lattice));
      s.disk_table.push_back(float(fluid_disk_slope(q, rho) / lattice));
    }
  }
  return s;
}

void build_large_grid(const hs_grid& grid, std::span<const hs_float2> centre, LargeGrid& out) {
  const std::size_t cells = std::size_t(grid.nx) * std::size_t(grid.ny);
  out.cell_count.assign(cells, 0u);
  out.cell_start.assign(cells, 0u);
  out.cell_index.resize(centre.size());
  std::vector<int> cell(centre.size());
  for (std::size_t l = 0; l < centre.size(); ++l) {
    cell[l] = hs_fluid_large_cell(grid, centre[l]);
    ++out.cell_count[std::size_t(cell[l])];
  }
  unsigned int running = 0;
  for (std::size_t c = 0; c < cells; ++c) {
    out.cell_start[c] = running;
    running += out.cell_count[c];
  }
  // In index order: each cell's run ascends.
  std::vector<unsigned int> cursor = out.cell_start;
  for (std::size_t l = 0; l < centre.size(); ++l) out.cell_index[cursor[std::size_t(cell[l])]++] = unsigned(l);
}

void fluid_large_forces(std::span<const hs_float2> reaction, std::size_t large_count, const hs_fluid_params& p,
                        std::vector<hs_float2>& force) {
  const double scale = double(p.mass) * double(p.inv_dt) * double(p.inv_dt);
  const double per_dv = double(p.mass) * double(p.inv_dt);
  force.resize(large_count);
  for (std::size_t l = 0; l < large_count; ++l) {
    double dx = 0.0, dy = 0.0;
    for (int k = 0; k < p.iterations; ++k) {
      dx += reaction[std::size_t(k) * large_count + l].x;
      dy += reaction[std::size_t(k) * large_count + l].y;
    }
    const hs_float2 dv = reaction[std::size_t(p.iterations) * large_count + l];
    force[l] = {float(-(dx * scale + double(dv.x) * per_dv)), float(-(dy * scale + double(dv.y) * per_dv))};
  }
}

FluidDispatch serial_fluid_dispatch() {
  FluidDispatch d;
  d.for_range = [](std::size_t n, const std::function<void(std::size_t, std::size_t)>& body) { body(0, n); };
  d.build_grid = [](const hs_grid& grid, std::span<const hs_float2> position, std::span<const std::int32_t> id,
                    CellGrid& cells) { build_grid_reference(grid, position, id, cells); };
  return d;
}

hs_fluid_params fluid_pass_setup(const FluidSetup& setup, const SmallState& state, std::span<const hs_wall> walls,
                                 CellGrid& cells) {
  hs_fluid_params p = setup.params;
  p.count = int(state.position.size());
  p.wall_count = int(walls.size());
  build_grid_reference(p.grid, state.position, state.id, cells);
  return p;
}

PbfSolver::PbfSolver(const Scene& scene, const PhysicsParams& physics) : setup_(make_fluid_setup(scene, physics)) {}

unsigned int PbfSolver::step(const SmallState& current, std::span<const hs_wall> walls,
                               const FluidDispatch& dispatch, SmallState& next, CellGrid& cells,
                               StepProfile& profile) {
  static const LargeState kNoLarge;
  std::vector<hs_float2> no_force;
  return step(current, kNoLarge, walls, dispatch, next, cells, profile, no_force);
}

unsigned int PbfSolver::step(const SmallState& current, const LargeState& large, std::span<const hs_wall> walls,
                               const FluidDispatch& dispatch, SmallState& next, CellGrid& cells,
                               StepProfile& profile, std::vector<hs_float2>& large_force,
                               const BodyContacts& bodies) {
  const std::size_t n = current.position.size();
  const std::size_t large_count = large.position.size();
  // The rigid bodies' shapes (cl/fluid_bodies.h), boundaries beside the large particles.
  const hs_body_shape* shapes = bodies.shapes.data();
  const int shape_count = int(bodies.shapes.size());
  const bool with_bodies = shape_count > 0;
  const bool coupled = large_count > 0 || with_bodies;
  hs_fluid_params p = setup_.params;
  p.count = int(n);
  p.wall_count = int(walls.size());
  p.large_count = int(large_count);
  const float* table = setup_.wall_table.data();
  const hs_float2 gravity{p.gravity_x, p.gravity_y};
  predicted_.resize(n);
  corrected_.resize(n);
  pushed_.resize(n);
  velocity_.resize(n);
  lambda_.resize(n);
  density_.resize(n);
  failure_.resize(n);
  next.position.resize(n);
  next.velocity.resize(n);
  next.id = current.id;
  hs_fluid_disks disks{};
  if (coupled) {
    cap_.resize(n);
    moved_.resize(n);
    disk_pushed_.resize(n);
    reaction_.resize(std::size_t(p.iterations + 1) * large_count);
    build_large_grid(p.large_grid, large.position, large_grid_);
    disks = {large.position.data(),          large.radius.data(),           large.velocity.data(),
             large_grid_.cell_start.data(), large_grid_.cell_count.data(), large_grid_.cell_index.data(),
             setup_.disk_table.data()};
  }

  {
    PhaseTimer t(profile, Phase::integrate_small);
    dispatch.for_range(n, [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        const hs_float2 v = current.velocity[i] + gravity * p.dt;
        predicted_[i] = current.position[i] + v * p.dt;
        pushed_[i] = hs_float2{0.0f, 0.0f};
      }
    });
  }
  {
    PhaseTimer t(profile, Phase::grid_build);
    dispatch.build_grid(p.grid, predicted_, current.id, cells);
  }
  const int* cell_of = cells.cell_of.data();
  const unsigned int* cell_start = cells.cell_start.data();
  const unsigned int* cell_count = cells.cell_count.data();
  const unsigned int* cell_particles = cells.cell_particles.data();
  for (int k = 0; k < p.iterations; ++k) {
    {
      PhaseTimer t(profile, Phase::fluid_density);
      dispatch.for_range(n, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i)
          lambda_[i] = with_bodies
                           ? hs_fluid_lambda_bodies(int(i), predicted_.data(), cell_of, cell_start, cell_count,
                                                    cell_particles, walls.data(), table, disks, shapes, shape_count,
                                                    p, &density_[i])
                       : coupled ? hs_fluid_lambda_coupled(int(i), predicted_.data(), cell_of, cell_start, cell_count,
                                                           cell_particles, walls.data(), table, disks, p, &density_[i])
                                 : hs_fluid_lambda(int(i), predicted_.data(), cell_of, cell_start, cell_count,
                                                   cell_particles, walls.data(), table, p, &density_[i]);
      });
    }
    {
      PhaseTimer t(profile, Phase::fluid_correction);
      dispatch.for_range(n, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
          if (coupled) {
            hs_fluid_coupled_record record;
            // With bodies, their reactions go to bodies.sums (fixed point):
            // per particle, whatever the slots and threads.
            corrected_[i] =
                with_bodies
                    ? hs_fluid_correct_bodies(int(i), predicted_.data(), current.position[i], lambda_.data(), cell_of,
                                              cell_start, cell_count, cell_particles, walls.data(), table, disks,
                                              shapes, shape_count, p, bodies.params, bodies.sums, &record)
                    : hs_fluid_correct_coupled(int(i), predicted_.data(), current.position[i], lambda_.data(),
                                               cell_of, cell_start, cell_count, cell_particles, walls.data(), table,
                                               disks, p, &record);
            cap_[i] = record.cap;
            moved_[i] = record.moved;
            disk_pushed_[i] = record.disk_pushed;
            pushed_[i] += record.wall_push;
            continue;
          }
          hs_float2 from_walls;
          const hs_float2 moved =
              predicted_[i] + hs_fluid_correction(int(i), predicted_.data(), lambda_.data(), cell_of, cell_start,
                                                  cell_count, cell_particles, walls.data(), table, p, &from_walls);
          corrected_[i] = hs_fluid_keep_inside(moved, current.position[i], walls.data(), p);
          pushed_[i] += from_walls + (corrected_[i] - moved);
        }
      });
    }
    if (coupled) {
      // Each large particle gathers the fluid's displacements it caused
      // (its share of the corrections, capped as they were, and its
      // pushes) over the fluid grid's cells within its reach.
      PhaseTimer t(profile, Phase::large_small);
      hs_float2* out = reaction_.data() + std::size_t(k) * large_count;
      dispatch.for_range(large_count, [&](std::size_t begin, std::size_t end) {
        for (std::size_t l = begin; l < end; ++l)
          out[l] = hs_fluid_large_reaction(int(l), predicted_.data(), lambda_.data(), cap_.data(), moved_.data(),
                                           disk_pushed_.data(), cell_of, cell_start, cell_count, cell_particles,
                                           disks, p);
      });
    }
    std::swap(predicted_, corrected_);
  }
  {
    PhaseTimer viscosity_timer(profile, Phase::fluid_viscosity);
    dispatch.for_range(n, [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) velocity_[i] = (predicted_[i] - current.position[i]) * p.inv_dt;
    });
    const float radius2 = p.wall_gap * p.wall_gap;
    dispatch.for_range(n, [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        hs_float2 v = hs_fluid_xsph(int(i), predicted_.data(), velocity_.data(), cell_of, cell_start, cell_count,
                                    cell_particles, walls.data(), table, p);
        if (with_bodies)
          v += hs_fluid_disks_drag(predicted_[i], velocity_[i], cell_of[i], disks, p) +
               hs_fluid_shapes_drag(predicted_[i], velocity_[i], shapes, shape_count, table, disks.table, p,
                                    bodies.params, bodies.sums);
        else if (coupled)
          v += hs_fluid_disks_drag(predicted_[i], velocity_[i], cell_of[i], disks, p);
        const hs_float2 x = predicted_[i];
        next.position[i] = x;
        next.velocity[i] = v;
        failure_[i] = hs_fluid_step_failure(x, v, current.position[i], unsigned(current.id[i]), radius2);
      }
    });
  }
  unsigned int failure = HS_NO_FAILURE;
  for (std::size_t i = 0; i < n; ++i) failure = std::min(failure, failure_[i]);
  // The walls' force in the grid's order (ascending id within a cell), so
  // that it does not depend on the slots; the particles outside the grid
  // are in no cell and push no wall.
  double fx = 0.0, fy = 0.0;
  for (const unsigned int i : cells.cell_particles) {
    fx += pushed_[i].x;
    fy += pushed_[i].y;
  }
  const double scale = double(p.mass) * double(p.inv_dt) * double(p.inv_dt);
  wall_force_ = {float(fx * scale), float(fy * scale)};
  if (coupled) {
    // The disks' drag on the fluid, gathered per large particle, then the
    // reactions: minus m dx / dt^2 and minus m dv / dt.
    PhaseTimer t(profile, Phase::large_small);
    hs_float2* out = reaction_.data() + std::size_t(p.iterations) * large_count;
    dispatch.for_range(large_count, [&](std::size_t begin, std::size_t end) {
      for (std::size_t l = begin; l < end; ++l)
        out[l] = hs_fluid_large_drag(int(l), predicted_.data(), velocity_.data(), cell_start, cell_count,
                                     cell_particles, disks, p);
    });
    fluid_large_forces(reaction_, large_count, p, large_force);
  }
  return failure;
}

void PbfSolver::relative_density(const SmallState& state, std::span<const hs_wall> walls,
                                   std::vector<float>& out) const {
  CellGrid cells;
  const hs_fluid_params p = fluid_pass_setup(setup_, state, walls, cells);
  out.resize(state.position.size());
  for (std::size_t i = 0; i < state.position.size(); ++i)
    hs_fluid_lambda(int(i), state.position.data(), cells.cell_of.data(), cells.cell_start.data(),
                    cells.cell_count.data(), cells.cell_particles.data(), walls.data(), setup_.wall_table.data(), p,
                    &out[i]);
}

}  // namespace hetsim
