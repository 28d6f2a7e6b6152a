#include "host/fluid_reference.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "cl/fluid.h"
#include "cl/fluid_bodies.h"
#include "cl/grid.h"
#include "cl/integrate.h"
#include "host/errors.h"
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
  hs_grid g{};
  g.origin_x = scene.domain_min[0];
  g.origin_y = scene.domain_min[1];
  g.inv_cell_size = float(1.0 / cell);
  const double nx = std::floor((double(scene.domain_max[0]) - scene.domain_min[0]) / cell) + 1.0;
  const double ny = std::floor((double(scene.domain_max[1]) - scene.domain_min[1]) / cell) + 1.0;
  constexpr double kMaxCells = double(1ll << 28);
  if (nx * ny > kMaxCells) {
    char value[128];
    std::snprintf(value, sizeof value, "[%g, %g]..[%g, %g]", scene.domain_min[0], scene.domain_min[1],
                  scene.domain_max[0], scene.domain_max[1]);
    throw SceneError(scene.source, "domain", value,
                     "needs " + std::to_string((long long)(nx * ny)) + " fluid grid cells of size h = " +
                         std::to_string(h) + ", more than the 268435456 allowed; shrink the domain");
  }
  g.nx = int(nx);
  g.ny = int(ny);
  return g;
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

double fluid_default_dt(const Scene& scene) {
  const double gx = scene.gravity[0], gy = scene.gravity[1];
  const double g = std::sqrt(gx * gx + gy * gy);
  double speed = 0.0;
  if (g > 0.0) {
    const double extent = (double(scene.domain_max[0]) - scene.domain_min[0]) * std::abs(gx) / g +
                          (double(scene.domain_max[1]) - scene.domain_min[1]) * std::abs(gy) / g;
    speed = std::sqrt(2.0 * g * extent);
  }
  for (const SmallParticle& p : scene.small) speed = std::max(speed, std::sqrt(double(p.vx) * p.vx + double(p.vy) * p.vy));
  return speed > 0.0 ? kFluidCourant * fluid_spacing(scene) / speed : 0.0;
}

// A(q) = (12/pi) int_q^1 (1 - u)^2 u acos(q/u) du: the arc of radius u h
// beyond the line at distance q h subtends 2 acos(q/u).
double fluid_half_plane_share(double q) {
  if (q >= 1.0) return 0.0;
  q = std::max(q, 0.0);
  return 12.0 / kPi * simpson([q](double u) { return (1.0 - u) * (1.0 - u) * u * std::acos(std::min(1.0, q / u)); }, q, 1.0);
}

// dA/dq = -(12/pi) int_0^sqrt(1 - q^2) (1 - sqrt(q^2 + t^2))^2 dt (u^2 = q^2 + t^2).
double fluid_half_plane_slope(double q) {
  if (q >= 1.0) return 0.0;
  q = std::max(q, 0.0);
  return -12.0 / kPi * simpson([q](double t) {
    const double u = std::sqrt(q * q + t * t);
    return (1.0 - u) * (1.0 - u);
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

FluidDispatch serial_fluid_dispatch() {
  FluidDispatch d;
  d.for_range = [](std::size_t n, const std::function<void(std::size_t, std::size_t)>& body) { body(0, n); };
  d.build_grid = [](const hs_grid& grid, std::span<const hs_float2> position, std::span<const std::int32_t> id,
                    CellGrid& cells) { build_grid_reference(grid, position, id, cells); };
  return d;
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
  const bool coupled = large_count > 0 || shape_count > 0;
  const int lc = int(large_count);
  const hs_float2* centre = large.position.data();
  const float* radius = large.radius.data();
  hs_fluid_params p = setup_.params;
  p.count = int(n);
  p.wall_count = int(walls.size());
  const float* table = setup_.wall_table.data();
  const float* disk_table = setup_.disk_table.data();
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
  if (coupled) {
    cap_.resize(n);
    moved_.resize(n);
    disk_pushed_.resize(n);
    large_dx_.assign(2 * large_count, 0.0);
    large_dv_.assign(2 * large_count, 0.0);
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
  for (int k = 0; k < p.iterations; ++k) {
    {
      PhaseTimer t(profile, Phase::fluid_density);
      dispatch.for_range(n, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
          if (!coupled) {
            lambda_[i] = hs_fluid_lambda(int(i), predicted_.data(), cells.cell_of.data(), cells.cell_start.data(),
                                         cells.cell_count.data(), cells.cell_particles.data(), walls.data(), table,
                                         p, &density_[i]);
            continue;
          }
          hs_float2 grad_wall, grad_disks;
          const float wall_share = hs_fluid_wall_density(predicted_[i], walls.data(), table, p, &grad_wall);
          const float disk_share =
              hs_fluid_disks_density(predicted_[i], centre, radius, lc, disk_table, p, &grad_disks);
          hs_float2 grad_bodies;
          const float body_share =
              hs_fluid_shapes_density(predicted_[i], shapes, shape_count, table, disk_table, p, &grad_bodies);
          lambda_[i] = hs_fluid_lambda_bounded(int(i), predicted_.data(), cells.cell_of.data(),
                                               cells.cell_start.data(), cells.cell_count.data(),
                                               cells.cell_particles.data(), wall_share + disk_share + body_share,
                                               grad_wall + grad_disks + grad_bodies, p, &density_[i]);
        }
      });
    }
    PhaseTimer t(profile, Phase::fluid_correction);
    dispatch.for_range(n, [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        hs_float2 from_walls;
        if (!coupled) {
          const hs_float2 moved =
              predicted_[i] + hs_fluid_correction(int(i), predicted_.data(), lambda_.data(), cells.cell_of.data(),
                                                  cells.cell_start.data(), cells.cell_count.data(),
                                                  cells.cell_particles.data(), walls.data(), table, p, &from_walls);
          corrected_[i] = hs_fluid_keep_inside(moved, current.position[i], walls.data(), p);
          pushed_[i] += from_walls + (corrected_[i] - moved);
          continue;
        }
        hs_float2 dx = hs_fluid_pair_correction(int(i), predicted_.data(), lambda_.data(), cells.cell_of.data(),
                                                cells.cell_start.data(), cells.cell_count.data(),
                                                cells.cell_particles.data(), p);
        hs_float2 grad_wall, grad_disks;
        hs_fluid_wall_density(predicted_[i], walls.data(), table, p, &grad_wall);
        hs_fluid_disks_density(predicted_[i], centre, radius, lc, disk_table, p, &grad_disks);
        hs_float2 grad_bodies;
        hs_fluid_shapes_density(predicted_[i], shapes, shape_count, table, disk_table, p, &grad_bodies);
        from_walls = grad_wall * lambda_[i];
        dx += from_walls;
        dx += grad_disks * lambda_[i];
        dx += grad_bodies * lambda_[i];
        cap_[i] = hs_fluid_cap_factor(dx, p);
        const hs_float2 moved = predicted_[i] + dx * cap_[i];
        moved_[i] = moved;
        hs_float2 unused;
        const hs_float2 outside = hs_fluid_keep_outside_disks(moved, centre, radius, lc, p, -1, &unused);
        disk_pushed_[i] = (outside.x != moved.x || outside.y != moved.y) ? 1 : 0;
        const hs_float2 clear = hs_fluid_shapes_correct(predicted_[i], outside, lambda_[i] * cap_[i], shapes,
                                                        shape_count, table, disk_table, p, bodies.params, bodies.sums);
        corrected_[i] = hs_fluid_keep_inside(clear, current.position[i], walls.data(), p);
        pushed_[i] += from_walls + (corrected_[i] - clear);
      }
    });
    if (coupled) {
      // Each large particle gathers the fluid's displacements it caused
      // (its share of the corrections, capped as they were, and its
      // pushes), over the fluid particles in slot order.
      dispatch.for_range(large_count, [&](std::size_t begin, std::size_t end) {
        for (std::size_t l = begin; l < end; ++l) {
          double sx = 0.0, sy = 0.0;
          for (std::size_t i = 0; i < n; ++i) {
            hs_float2 g;
            hs_fluid_disk_share(predicted_[i], centre[l], radius[l], disk_table, p, &g);
            hs_float2 part = g * lambda_[i] * cap_[i];
            if (disk_pushed_[i]) {
              hs_float2 push;
              hs_fluid_keep_outside_disks(moved_[i], centre, radius, lc, p, int(l), &push);
              part += push;
            }
            sx += part.x;
            sy += part.y;
          }
          large_dx_[2 * l] += sx;
          large_dx_[2 * l + 1] += sy;
        }
      });
    }
    std::swap(predicted_, corrected_);
  }
  PhaseTimer viscosity_timer(profile, Phase::fluid_viscosity);
  dispatch.for_range(n, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) velocity_[i] = (predicted_[i] - current.position[i]) * p.inv_dt;
  });
  const float radius2 = p.wall_gap * p.wall_gap;
  dispatch.for_range(n, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      hs_float2 v = hs_fluid_xsph(int(i), predicted_.data(), velocity_.data(), cells.cell_of.data(),
                                  cells.cell_start.data(), cells.cell_count.data(), cells.cell_particles.data(),
                                  walls.data(), table, p);
      if (coupled)
        v += hs_fluid_disks_drag(predicted_[i], velocity_[i], centre, radius, large.velocity.data(), lc, disk_table,
                                 p) +
             hs_fluid_shapes_drag(predicted_[i], velocity_[i], shapes, shape_count, table, disk_table, p,
                                  bodies.params, bodies.sums);
      const hs_float2 x = predicted_[i];
      next.position[i] = x;
      next.velocity[i] = v;
      const hs_float2 step = x - current.position[i];
      unsigned int failure = HS_NO_FAILURE;
      if (!(hs_isfinite(x.x) && hs_isfinite(x.y) && hs_isfinite(v.x) && hs_isfinite(v.y)))
        failure = hs_failure(unsigned(current.id[i]), HS_STEP_NON_FINITE);
      else if (step.x * step.x + step.y * step.y > radius2)
        failure = hs_failure(unsigned(current.id[i]), HS_STEP_TOO_FAST);
      failure_[i] = failure;
    }
  });
  unsigned int failure = HS_NO_FAILURE;
  double fx = 0.0, fy = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    failure = std::min(failure, failure_[i]);
    fx += pushed_[i].x;
    fy += pushed_[i].y;
  }
  const double scale = double(p.mass) * double(p.inv_dt) * double(p.inv_dt);
  wall_force_ = {float(fx * scale), float(fy * scale)};
  if (coupled) {
    // The disks' drag on the fluid, gathered per large particle in slot order.
    if (p.viscosity > 0.0f) {
      dispatch.for_range(large_count, [&](std::size_t begin, std::size_t end) {
        for (std::size_t k = begin; k < end; ++k) {
          double sx = 0.0, sy = 0.0;
          for (std::size_t i = 0; i < n; ++i) {
            hs_float2 g;
            const float share = hs_fluid_disk_share(predicted_[i], centre[k], radius[k], disk_table, p, &g);
            if (!(share > 0.0f)) continue;
            const hs_float2 dv = (large.velocity[k] - velocity_[i]) * (p.viscosity * share);
            sx += dv.x;
            sy += dv.y;
          }
          large_dv_[2 * k] = sx;
          large_dv_[2 * k + 1] = sy;
        }
      });
    }
    // Reactions: minus m dx / dt^2 and minus m dv / dt.
    const double per_dv = double(p.mass) * double(p.inv_dt);
    large_force.resize(large_count);
    for (std::size_t k = 0; k < large_count; ++k)
      large_force[k] = {float(-(large_dx_[2 * k] * scale + large_dv_[2 * k] * per_dv)),
                        float(-(large_dx_[2 * k + 1] * scale + large_dv_[2 * k + 1] * per_dv))};
  }
  return failure;
}

void PbfSolver::relative_density(const SmallState& state, std::span<const hs_wall> walls,
                                   std::vector<float>& out) const {
  hs_fluid_params p = setup_.params;
  p.count = int(state.position.size());
  p.wall_count = int(walls.size());
  CellGrid cells;
  build_grid_reference(p.grid, state.position, state.id, cells);
  out.resize(state.position.size());
  for (std::size_t i = 0; i < state.position.size(); ++i)
    hs_fluid_lambda(int(i), state.position.data(), cells.cell_of.data(), cells.cell_start.data(),
                    cells.cell_count.data(), cells.cell_particles.data(), walls.data(), setup_.wall_table.data(), p,
                    &out[i]);
}

}  // namespace hetsim
