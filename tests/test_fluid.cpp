// The fluid material (docs/physics.md, "The fluid"): its kernels, the
// validation cases (a hydrostatic column, the dam break against Martin &
// Moyce, momentum, no leaks), and the modes that run it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "cl/fluid.h"
#include "host/errors.h"
#include "host/fluid_reference.h"
#include "host/physics.h"
#include "host/reference.h"
#include "tests/fluid_checks.h"
#include "tests/test_support.h"

namespace hetsim {
namespace {

std::string scene_path(const std::string& name) { return std::string(HETSIM_SOURCE_DIR) + "/scenes/" + name; }

// A block of fluid particles on the lattice, nx by ny, from (x0, y0).
void add_block(Scene& s, float x0, float y0, int nx, int ny) {
  const float d = 2.0f * s.small_radius;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) s.small.push_back({x0 + d * (float(i) + 0.5f), y0 + d * (float(j) + 0.5f), 0.0f, 0.0f});
}

TEST(FluidKernels, SpikyKernelsIntegrateToOne) {
  hs_fluid_params p{};
  const double h = 0.01;
  p.h = float(h);
  p.inv_h = float(1.0 / h);
  p.w2_norm = float(6.0 / (std::numbers::pi * h * h));
  p.w3_norm = float(10.0 / (std::numbers::pi * h * h));
  double w2 = 0.0, w3 = 0.0;
  const int n = 800;
  const double cell = 2.0 * h / n;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = -h + (i + 0.5) * cell, y = -h + (j + 0.5) * cell;
      const float r = float(std::sqrt(x * x + y * y));
      w2 += hs_fluid_w2(r, p) * cell * cell;
      w3 += hs_fluid_w3(r, p) * cell * cell;
    }
  EXPECT_NEAR(w2, 1.0, 1e-3);
  EXPECT_NEAR(w3, 1.0, 1e-3);
  EXPECT_EQ(hs_fluid_w2(float(h), p), 0.0f);
}

TEST(FluidKernels, TheHalfPlaneShareAndItsSlopeAgree) {
  EXPECT_NEAR(fluid_half_plane_share(0.0), 0.5, 1e-6);  // half the kernel
  EXPECT_EQ(fluid_half_plane_share(1.0), 0.0);
  for (double q : {0.05, 0.3, 0.6, 0.9}) {
    const double e = 1e-4;
    const double slope = (fluid_half_plane_share(q + e) - fluid_half_plane_share(q - e)) / (2 * e);
    EXPECT_NEAR(fluid_half_plane_slope(q), slope, 1e-3) << "q = " << q;
  }
  // The lattice sum tends to the continuum's 1 as h grows (the self term
  // 6 / (pi s^2) dominates the excess).
  EXPECT_NEAR(fluid_lattice_sum(2.0), 1.0, 0.15);
  EXPECT_LT(std::abs(fluid_lattice_sum(4.0) - 1.0), std::abs(fluid_lattice_sum(2.0) - 1.0));
  EXPECT_NEAR(fluid_lattice_sum(4.0), 1.0, 0.05);
}

// A column at rest in a tank: rest dense inside, and the bottom wall carries
// its weight, rho0 g H per unit width.
TEST(FluidValidation, HydrostaticColumnHoldsRestDensityAndItsWeight) {
  const Scene scene = load_scene(scene_path("hydrostatic.json"));
  const PhysicsParams physics = derive_physics(scene);
  PbfSolver solver(scene, physics);
  const test::Column c = test::settle_column(scene, physics, solver);
  RecordProperty("mean_density_deviation", std::to_string(c.mean_density - 1.0));
  RecordProperty("bottom_force_ratio", std::to_string(c.bottom_force / c.weight));
  test::expect_column_at_rest(c);
}

// The front of the dam break, Z = x/a at T = t sqrt(2g/a), within 10 % of
// Martin & Moyce's measurements for T <= 2.5 (tests/data/martin_moyce_1952.csv).
TEST(FluidValidation, DamBreakFrontFollowsMartinAndMoyce) {
  const std::vector<test::FrontPoint> front = test::dam_break_front(load_scene(scene_path("dam_break.json")));
  ASSERT_EQ(front.size(), 3u);
  for (const test::FrontPoint& f : front)
    EXPECT_LE(std::abs(f.simulated - f.measured) / f.measured, 0.10)
        << "T = " << f.T << ": Z = " << f.simulated << ", measured " << f.measured;
}

// The dam break runs on until it has hit the far wall and sloshed back: no
// particle ever leaves the tank (its walls are at x = 0, 0.5 and y = 0, 0.3).
TEST(FluidValidation, NoParticleLeavesTheTank) {
  Simulation sim(load_scene(scene_path("dam_break.json")), {Mode::cpu, ""});
  for (int block = 0; block < 30; ++block) {
    for (int s = 0; s < 100; ++s) sim.step();
    for (const ParticleRecord& p : sim.particles()) {
      ASSERT_TRUE(p.x > 0.0f && p.x < 0.5f && p.y > 0.0f && p.y < 0.3f)
          << "particle " << p.id << " at (" << p.x << ", " << p.y << ") after " << sim.steps_taken() << " steps";
    }
  }
}

// The hydrostatic column in a tank that rocks by 15 degrees every second:
// the moving walls keep every centre inside (on the inner side of each of
// the four walls where they are now) and nothing blows up.
TEST(FluidValidation, ARockingTankKeepsItsLiquidIn) {
  Scene scene = load_scene(scene_path("hydrostatic.json"));
  scene.domain_min = {-0.1f, -0.1f};
  scene.domain_max = {0.2f, 0.3f};
  WallMotion motion;
  motion.pivot = {0.05f, 0.1f};
  motion.rotation_amplitude = float(15.0 * std::numbers::pi / 180.0);
  motion.period = 1.0f;
  scene.walls[0].motion = motion;
  Simulation sim(scene, {Mode::cpu, ""});
  const int steps = int(1.0 / sim.physics().dt);
  while (sim.steps_taken() < steps) {
    for (int s = 0; s < 100; ++s) sim.step();
    const std::vector<hs_wall> walls = sim.walls_now();
    ASSERT_EQ(walls.size(), 4u);
    // The tank's centre is on the inner side of every wall.
    const hs_float2 centre{0.05f, 0.1f};
    for (const ParticleRecord& p : sim.particles()) {
      for (const hs_wall& w : walls) {
        auto side = [&](hs_float2 x) { return (w.bx - w.ax) * (x.y - w.ay) - (w.by - w.ay) * (x.x - w.ax); };
        ASSERT_GT(side({p.x, p.y}) * side(centre), 0.0f)
            << "particle " << p.id << " at (" << p.x << ", " << p.y << ") left the tank by " << sim.steps_taken()
            << " steps";
      }
    }
  }
}

// A square of liquid, 20 by 20 particles of radius 5 mm, without walls or
// gravity.
Scene free_blob() {
  Scene s = test::empty_scene();
  s.small_radius = 0.005f;
  s.fluid = FluidMaterial{};
  s.fluid->rest_density = 1000.0f;
  add_block(s, -0.1f, -0.1f, 20, 20);
  return s;
}

// Without walls and gravity, a blob with random velocities keeps its
// momentum: every pair term is antisymmetric.
TEST(Fluid, MomentumIsConservedWithoutWallsAndGravity) {
  const test::Momentum m = test::run_with_random_velocities(free_blob(), 3);
  EXPECT_NEAR(m.after[0], m.before[0], 1e-4 * m.before[2]);
  EXPECT_NEAR(m.after[1], m.before[1], 1e-4 * m.before[2]);
  EXPECT_LT(m.after[2], m.before[2]) << "XSPH damps the relative motion";
}

// Large particles in a fluid scene keep their granular contacts with each
// other and the walls (besides being boundaries of the liquid): two fall
// onto the floor beside the column, one onto another; the step shrinks to their
// contacts; the cpu mode gives the reference's bits.
TEST(Fluid, LargeParticlesKeepTheirContactsBesideTheFluid) {
  Scene scene = load_scene(scene_path("dam_break.json"));
  scene.small.resize(320);  // the column's bottom ten rows
  scene.large_density = 500.0f;
  scene.large = {{0.3f, 0.021f, 0.0f, 0.0f, 0.02f}, {0.3f, 0.065f, 0.0f, 0.0f, 0.02f}, {0.42f, 0.04f, 0.0f, 0.0f, 0.03f}};
  const PhysicsParams physics = derive_physics(scene);
  EXPECT_LT(physics.dt, fluid_default_dt(scene)) << "the large contacts need the smaller step";
  EXPECT_FLOAT_EQ(physics.dt, physics.contact_time / kDefaultStepsPerContact);
  Simulation reference(scene, {Mode::reference, ""}), cpu(scene, {Mode::cpu, "", 2});
  const int steps = int(0.3 / physics.dt);
  const std::vector<ParticleRecord> expected = test::run(reference, steps);
  EXPECT_EQ(test::first_difference(test::run(cpu, steps), expected), "");
  std::vector<ParticleRecord> large;
  for (const ParticleRecord& p : expected)
    if (p.group == Group::large) large.push_back(p);
  ASSERT_EQ(large.size(), 3u);
  // At rest on the floor (y = 0), the second on the first.
  EXPECT_NEAR(large[0].y, 0.02f, 0.002f);
  EXPECT_NEAR(large[1].y, 0.06f, 0.004f);
  EXPECT_NEAR(large[2].y, 0.03f, 0.002f);
  for (const ParticleRecord& p : large) EXPECT_LT(std::hypot(p.vx, p.vy), 0.05f) << "large " << p.id;
}

// The pool's passes give the reference's bits at any thread count.
TEST(FluidDeterminism, CpuMatchesTheReferenceBitForBitAtAnyThreadCount) {
  const Scene scene = load_scene(scene_path("dam_break.json"));
  Simulation reference(scene, {Mode::reference, ""});
  const std::vector<ParticleRecord> expected = test::run(reference, 120);
  for (int threads : {1, 2, 3, 8}) {
    for (int run = 0; run < 2; ++run) {
      Simulation sim(scene, {Mode::cpu, "", threads});
      EXPECT_EQ(test::first_difference(test::run(sim, 120), expected), "") << threads << " threads, run " << run;
    }
  }
}

// A particle that moves farther than its radius in one step stops the run
// with its id, and the state before the step is kept.
TEST(Fluid, ATooFastParticleStopsTheRunAndKeepsTheLastGoodState) {
  Scene s = test::empty_scene();
  s.small_radius = 0.005f;
  s.fluid = FluidMaterial{};
  s.fluid->rest_density = 1000.0f;
  s.gravity = {0.0f, -9.81f};
  add_block(s, 0.0f, 0.0f, 4, 4);
  const float dt = derive_physics(s).dt;
  s.dt = dt;  // a given dt: the default would shrink to the fast particle's speed
  s.small[5].vx = 3.0f * s.small_radius / dt;
  Simulation sim(s, {Mode::cpu, ""});
  const float x = sim.small_particle(5).x;
  try {
    sim.step();
    FAIL() << "no blow-up detected";
  } catch (const BlowUpError& e) {
    EXPECT_EQ(e.group(), Group::small);
    EXPECT_EQ(e.id(), 5);
    const std::string message = e.what();
    EXPECT_NE(message.find("fluid particle may move at most its radius"), std::string::npos) << message;
    EXPECT_EQ(message.find("stiffness"), std::string::npos) << message;
  }
  EXPECT_EQ(sim.steps_taken(), 0);
  EXPECT_EQ(sim.small_particle(5).x, x);
}

TEST(Fluid, AStillSceneWithoutGravityNeedsADt) {
  Scene s = test::empty_scene();
  s.small_radius = 0.005f;
  s.fluid = FluidMaterial{};
  s.fluid->rest_density = 1000.0f;
  add_block(s, 0.0f, 0.0f, 4, 4);
  try {
    derive_physics(s);
    FAIL() << "no error";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.field(), "dt") << e.what();
    EXPECT_NE(std::string(e.what()).find("give dt"), std::string::npos) << e.what();
  }
  s.dt = 1e-4f;
  EXPECT_EQ(derive_physics(s).dt, 1e-4f);
}

TEST(Fluid, ParametersAreDerivedFromTheScene) {
  const Scene scene = load_scene(scene_path("hydrostatic.json"));
  ASSERT_TRUE(scene.fluid);
  EXPECT_EQ(scene.fluid->rest_density, scene.small_density);
  const PhysicsParams physics = derive_physics(scene);
  // A lattice at the spacing has the rest density as its mass per area.
  const double d = 2.0 * scene.small_radius;
  EXPECT_NEAR(physics.small_mass / (d * d), 1000.0, 0.01);
  EXPECT_NEAR(physics.dt, kFluidCourant * d / std::sqrt(2.0 * 9.81 * 0.24), 1e-9);
}

// Coupling with large particles (docs/physics.md, "Coupling with large
// particles"): a tank 0.2 m wide with 0.08 m of liquid and one disk of
// radius 0.025 m, ρ_s/ρ0 = `ratio` (areal densities), its centre starting at
// the free surface; the liquid that the disk covers is left out.
Scene floating_disk_scene(float ratio) {
  Scene s = test::small_fluid_tank();
  const float radius = 0.025f, centre_y = 0.08f;
  add_block(s, 0.0f, 0.0f, 50, 20);
  std::erase_if(s.small, [&](const SmallParticle& p) {
    return std::hypot(p.x - 0.1f, p.y - centre_y) < radius + s.small_radius;
  });
  s.large_density = ratio * s.fluid->rest_density;
  s.large = {{0.1f, centre_y, 0.0f, 0.0f, radius}};
  return s;
}

// The area fraction of a disk (centre height y, radius r) below a level.
double submerged_fraction(double y, double r, double level) {
  const double depth = std::clamp(level - (y - r), 0.0, 2.0 * r);
  const double c = r - depth;
  return (r * r * std::acos(c / r) - c * std::sqrt(std::max(0.0, r * r - c * c))) / (std::numbers::pi * r * r);
}

struct Floating {
  double fraction = 0, y = 0, level = 0, speed = 0;
};
// Runs `seconds` of the scene and averages, over its last `window` s, the disk's
// height, the free surface's level (the top particles' centres plus a
// radius, away from the disk) and the submerged fraction.
Floating run_floating(const Scene& scene, double seconds, double window) {
  Simulation sim(scene, {Mode::cpu, ""});
  const double dt = derive_physics(scene).dt;
  const int steps = int(seconds / dt), average_from = int((seconds - window) / dt);
  Floating f;
  int samples = 0;
  for (int i = 0; i < steps; ++i) {
    sim.step();
    if (i < average_from || i % 10) continue;
    double top = -1.0;
    for (const ParticleRecord& p : sim.particles())
      if (p.group == Group::small && (p.x < 0.05f || p.x > 0.15f)) top = std::max(top, double(p.y));
    const ParticleRecord disk = sim.large_particle(0);
    const double level = top + scene.small_radius;
    f.y += disk.y;
    f.level += level;
    f.fraction += submerged_fraction(disk.y, disk.radius, level);
    f.speed = std::max(f.speed, double(std::hypot(disk.vx, disk.vy)));
    ++samples;
  }
  f.y /= samples;
  f.level /= samples;
  f.fraction /= samples;
  return f;
}

// Z-order sorting moves the fluid's slots, never its bits: every sum is a
// gather in cell order, ascending id within a cell (docs/execution.md,
// "Z-order sorting"). The cpu mode sorted, incrementally or fully, against
// the unsorted reference, by id, with and without large particles.
TEST(Fluid, ZOrderSortingGivesTheUnsortedBitsById) {
  Scene coupled = floating_disk_scene(0.5f);
  coupled.large.push_back({0.04f, 0.1f, 0.0f, -0.3f, 0.012f});
  for (const Scene& scene : {load_scene(scene_path("dam_break.json")), coupled})
    test::expect_cpu_sorting_matches(scene, 60);
}

// One step from the same state stored in shuffled slots: the same state by
// id, the same walls' force and the same force on each large particle.
TEST(Fluid, AStepGivesTheSameBitsWhateverTheSlotOrder) {
  Scene scene = floating_disk_scene(0.5f);
  scene.large.push_back({0.04f, 0.1f, 0.0f, -0.3f, 0.012f});
  const PhysicsParams physics = derive_physics(scene);
  const std::vector<hs_wall> walls = walls_at(scene, 0.0);
  PbfSolver solver(scene, physics);
  SmallState state = initial_small_state(scene), next;
  const LargeState large = initial_large_state(scene);
  CellGrid cells;
  StepProfile profile;
  std::vector<hs_float2> force, shuffled_force;
  for (int s = 0; s < 40; ++s) {  // the disks sink in and the liquid moves
    ASSERT_EQ(solver.step(state, large, walls, serial_fluid_dispatch(), next, cells, profile, force), HS_NO_FAILURE);
    std::swap(state, next);
  }
  ASSERT_EQ(solver.step(state, large, walls, serial_fluid_dispatch(), next, cells, profile, force), HS_NO_FAILURE);
  const hs_float2 wall_force = solver.last_wall_force();
  std::vector<std::uint32_t> order;
  const SmallState shuffled = test::shuffled_state(state, 4, order);
  SmallState shuffled_next;
  ASSERT_EQ(solver.step(shuffled, large, walls, serial_fluid_dispatch(), shuffled_next, cells, profile,
                        shuffled_force),
            HS_NO_FAILURE);
  EXPECT_GT(std::hypot(force[0].x, force[0].y), 0.0f) << "the fluid pushes the disk";
  EXPECT_EQ(std::memcmp(force.data(), shuffled_force.data(), force.size() * sizeof(hs_float2)), 0);
  const hs_float2 shuffled_wall_force = solver.last_wall_force();
  EXPECT_EQ(std::memcmp(&wall_force, &shuffled_wall_force, sizeof wall_force), 0)
      << wall_force.y << " N against " << shuffled_wall_force.y << " N";
  test::expect_same_bits_by_order(shuffled_next, next, order);
}

// The disk's share against a brute-force sum over the kernel's support, and
// the half-plane's as the disk grows.
TEST(FluidCoupling, TheDiskShareIsTheKernelsPartInsideTheDisk) {
  for (double rho : {0.5, 2.0, 5.0}) {
    for (double q : {0.0, 0.2, 0.5, 0.8}) {
      const int n = 600;
      double sum = 0.0;
      const double cell = 2.0 / n, dist = rho + q;
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          const double x = -1.0 + (i + 0.5) * cell, y = -1.0 + (j + 0.5) * cell;
          const double u = std::hypot(x, y);
          if (u < 1.0 && std::hypot(x - dist, y) < rho) sum += 6.0 / std::numbers::pi * (1 - u) * (1 - u) * cell * cell;
        }
      EXPECT_NEAR(fluid_disk_share(q, rho), sum, 2e-3) << "rho " << rho << ", q " << q;
    }
  }
  EXPECT_NEAR(fluid_disk_share(0.3, 1e4), fluid_half_plane_share(0.3), 1e-4);
  EXPECT_LT(fluid_disk_share(0.3, 3.0), fluid_half_plane_share(0.3));
  const double e = 1e-3;
  EXPECT_NEAR(fluid_disk_slope(0.4, 3.0), (fluid_disk_share(0.4 + e, 3.0) - fluid_disk_share(0.4 - e, 3.0)) / (2 * e),
              1e-3);
}

// The grid gathers (cl/fluid.h) meet every disk within reach: against
// all-pairs sums in double over random disks (a few outside the domain)
// and random fluid particles, both sides of the coupling.
TEST(FluidCoupling, TheGridGathersMeetEveryPairWithinReach) {
  Scene s = free_blob();
  s.domain_min = {-0.3f, -0.3f};
  s.domain_max = {0.3f, 0.3f};
  s.gravity = {0.0f, -9.81f};
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  const float lo = s.domain_min[0], span = s.domain_max[0] - s.domain_min[0];
  for (int k = 0; k < 60; ++k)
    s.large.push_back({lo - 0.02f + (span + 0.04f) * unit(rng), lo - 0.02f + (span + 0.04f) * unit(rng), unit(rng),
                       -unit(rng), 0.005f + 0.03f * unit(rng)});
  s.large_density = 500.0f;
  const PhysicsParams physics = derive_physics(s);
  const FluidSetup setup = make_fluid_setup(s, physics);
  hs_fluid_params p = setup.params;
  SmallState fluid;
  for (int i = 0; i < 3000; ++i) {
    fluid.position.push_back({lo + span * unit(rng), lo + span * unit(rng)});
    fluid.velocity.push_back({unit(rng), unit(rng)});
    fluid.id.push_back(i);
  }
  const LargeState large = initial_large_state(s);
  p.count = int(fluid.position.size());
  p.large_count = int(large.position.size());
  CellGrid cells;
  build_grid_reference(p.grid, fluid.position, fluid.id, cells);
  LargeGrid grid;
  build_large_grid(p.large_grid, large.position, grid);
  const hs_fluid_disks disks{large.position.data(),   large.radius.data(),     large.velocity.data(),
                             grid.cell_start.data(), grid.cell_count.data(), grid.cell_index.data(),
                             setup.disk_table.data()};
  std::vector<float> lambda(fluid.position.size()), cap(fluid.position.size(), 1.0f);
  for (float& l : lambda) l = -unit(rng);
  std::vector<double> all_pairs(2 * large.position.size(), 0.0);
  int met = 0;
  for (std::size_t i = 0; i < fluid.position.size(); ++i) {
    hs_float2 grad;
    const float share = hs_fluid_disks_density(fluid.position[i], cells.cell_of[i], disks, p, &grad);
    double expected = 0.0, gx = 0.0, gy = 0.0;
    for (std::size_t l = 0; l < large.position.size(); ++l) {
      hs_float2 g;
      expected += hs_fluid_disk_share(fluid.position[i], large.position[l], large.radius[l], disks.table, p, &g);
      gx += g.x;
      gy += g.y;
      all_pairs[2 * l] += double(g.x) * lambda[i];
      all_pairs[2 * l + 1] += double(g.y) * lambda[i];
    }
    met += expected > 0.0;
    EXPECT_NEAR(share, expected, 1e-5 * (1.0 + expected)) << "particle " << i;
    EXPECT_NEAR(grad.x, gx, 1e-4 * (1.0 + std::abs(gx))) << "particle " << i;
    EXPECT_NEAR(grad.y, gy, 1e-4 * (1.0 + std::abs(gy))) << "particle " << i;
  }
  EXPECT_GT(met, 300) << "the disks cover some of the fluid";
  std::vector<hs_float2> moved = fluid.position;
  std::vector<int> pushed(fluid.position.size(), 0);
  for (std::size_t l = 0; l < large.position.size(); ++l) {
    const hs_float2 r = hs_fluid_large_reaction(int(l), fluid.position.data(), lambda.data(), cap.data(), moved.data(),
                                                pushed.data(), cells.cell_of.data(), cells.cell_start.data(),
                                                cells.cell_count.data(), cells.cell_particles.data(), disks, p);
    const double scale = 1.0 + std::abs(all_pairs[2 * l]) + std::abs(all_pairs[2 * l + 1]);
    EXPECT_NEAR(r.x, all_pairs[2 * l], 1e-4 * scale) << "large " << l;
    EXPECT_NEAR(r.y, all_pairs[2 * l + 1], 1e-4 * scale) << "large " << l;
  }
  // A centre inside a disk is pushed out to r beyond its surface.
  const std::size_t l = 3;
  const hs_float2 inside = large.position[l] + hs_float2{0.5f * large.radius[l], 0.0f};
  const int cell = hs_cell_index(p.grid, inside);
  if (cell >= 0) {
    hs_float2 push;
    const hs_float2 out = hs_fluid_keep_outside_disks(inside, cell, disks, p, int(l), &push);
    EXPECT_GT(push.x, 0.0f);
    EXPECT_GE(std::hypot(out.x - large.position[l].x, out.y - large.position[l].y),
              large.radius[l] + 0.99f * p.wall_gap);
  }
}

TEST(FluidBuoyancy, ALightDiskFloatsWithItsDensityRatioSubmerged) {
  Scene scene = floating_disk_scene(0.5f);
  scene.material.stiffness = 2e4f;  // its walls' contacts never happen: a step as long as the fluid's
  const Floating f = run_floating(scene, 1.5, 0.5);
  std::printf("light disk: centre %.5f m, level %.5f m, submerged fraction %.4f (expected 0.5), speed %.4f m/s\n",
              f.y, f.level, f.fraction, f.speed);
  EXPECT_NEAR(f.fraction, 0.5, 0.025) << "centre " << f.y << " m, level " << f.level << " m";
  EXPECT_LT(f.speed, 0.05);
}

TEST(FluidBuoyancy, ADenseDiskSinksToTheFloor) {
  const Scene scene = floating_disk_scene(2.0f);
  const Floating f = run_floating(scene, 0.8, 0.2);
  std::printf("dense disk: centre %.5f m, level %.5f m\n", f.y, f.level);
  EXPECT_NEAR(f.y, 0.025, 0.002) << "at rest on the floor";
  EXPECT_GT(f.level, f.y + 0.025) << "under the surface";
}

// Without walls and gravity, a blob of liquid thrown at a disk (and the
// disk at it) keeps the system's momentum: the disk receives minus the
// fluid's displacements it causes.
TEST(FluidCoupling, MomentumIsConservedWithALargeParticleWithoutWalls) {
  Scene s = free_blob();
  std::erase_if(s.small, [](const SmallParticle& p) { return std::hypot(p.x, p.y) < 0.045f; });
  for (SmallParticle& p : s.small) p.vx = 0.3f;
  s.large_density = 500.0f;
  s.large = {{0.0f, 0.0f, -0.2f, 0.05f, 0.04f}};
  Simulation sim(s, {Mode::reference, ""});
  const double small_mass = fluid_particle_mass(s), large_mass = 500.0 * std::numbers::pi * 0.04 * 0.04;
  auto momentum = [&] {
    std::array<double, 3> m{0.0, 0.0, 0.0};
    for (const ParticleRecord& p : sim.particles()) {
      const double mass = p.group == Group::large ? large_mass : small_mass;
      m[0] += mass * p.vx;
      m[1] += mass * p.vy;
      m[2] += mass * std::hypot(p.vx, p.vy);
    }
    return m;
  };
  const auto before = momentum();
  const float large_vx = sim.large_particle(0).vx;
  for (int i = 0; i < 300; ++i) sim.step();
  const auto after = momentum();
  EXPECT_GT(sim.large_particle(0).vx, large_vx + 0.1f) << "the liquid pushed the disk";
  EXPECT_NEAR(after[0], before[0], 1e-4 * before[2]);
  EXPECT_NEAR(after[1], before[1], 1e-4 * before[2]);
}

// The coupling's gathers give the reference's bits at any thread count.
TEST(FluidCoupling, CpuMatchesTheReferenceBitForBitAtAnyThreadCount) {
  Scene scene = floating_disk_scene(0.5f);
  scene.large.push_back({0.04f, 0.1f, 0.0f, -0.3f, 0.012f});
  Simulation reference(scene, {Mode::reference, ""});
  const std::vector<ParticleRecord> expected = test::run(reference, 150);
  for (int threads = 1; threads <= 8; ++threads) {
    Simulation sim(scene, {Mode::cpu, "", threads});
    EXPECT_EQ(test::first_difference(test::run(sim, 150), expected), "") << threads << " threads";
  }
}

}  // namespace
}  // namespace hetsim
