// The fluid's sph solver (docs/physics.md, "The sph solver"): its derived
// constants and refusals, the validation cases (a hydrostatic column, the
// dam break against Martin & Moyce, momentum) and its determinism on the
// host. The device's bits: tests/test_kernels.cpp (each pass) and
// tests/test_fluid_device.cpp (every mode).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "host/errors.h"
#include "host/fluid_sph.h"
#include "host/physics.h"
#include "tests/fluid_checks.h"
#include "tests/test_support.h"

namespace hetsim {
namespace {

std::string scene_path(const std::string& name) { return std::string(HETSIM_SOURCE_DIR) + "/scenes/" + name; }

// A square of liquid, 20 by 20 particles of radius 5 mm, without walls or
// gravity, with the sph solver.
Scene free_sph_blob() {
  Scene s = test::empty_scene();
  s.small_radius = 0.005f;
  s.fluid = FluidMaterial{};
  s.fluid->solver = FluidSolver::sph;
  s.fluid->viscosity = kSphDefaultViscosity;
  s.fluid->rest_density = 1000.0f;
  const float d = 2.0f * s.small_radius;
  for (int j = 0; j < 20; ++j)
    for (int i = 0; i < 20; ++i) s.small.push_back({-0.1f + d * (float(i) + 0.5f), -0.1f + d * (float(j) + 0.5f), 0, 0});
  return s;
}

TEST(FluidSph, ConstantsAreDerivedFromTheSoundSpeed) {
  const Scene scene = load_scene(scene_path("hydrostatic_sph.json"));
  ASSERT_EQ(scene.fluid->solver, FluidSolver::sph);
  EXPECT_EQ(scene.fluid->viscosity, kSphDefaultViscosity);
  const SphConstants c = sph_constants(scene);
  const double fall = std::sqrt(2.0 * 9.81 * 0.24);  // the domain's height
  EXPECT_NEAR(c.sound_speed / (10.0 * fall), 1.0, 1e-6);  // the domain is in float
  EXPECT_NEAR(c.stiffness / (100.0 * fall * fall), 1.0, 1e-6);
  EXPECT_NEAR(c.near_stiffness, kSphNearFraction * c.stiffness, 1e-9);
  EXPECT_NEAR(c.h, 2.0 * 2.0 * scene.small_radius, 1e-9);
  EXPECT_NEAR(c.viscosity_rate, kSphDefaultViscosity * c.sound_speed / c.h, 1e-6);
  const PhysicsParams physics = derive_physics(scene);
  EXPECT_NEAR(physics.dt, kSphCourant * c.h / c.sound_speed, 1e-9);
  // A given k sets the sound speed, c = sqrt(k), and k_near follows it.
  Scene given = scene;
  given.fluid->pressure_stiffness = 400.0f;
  const SphConstants g = sph_constants(given);
  EXPECT_NEAR(g.sound_speed, 20.0, 1e-9);
  EXPECT_NEAR(g.near_stiffness, kSphNearFraction * 400.0, 1e-9);
  given.fluid->near_pressure_stiffness = 0.0f;
  EXPECT_EQ(sph_constants(given).near_stiffness, 0.0);
  // pbf keeps its own defaults.
  EXPECT_EQ(load_scene(scene_path("hydrostatic.json")).fluid->viscosity, FluidMaterial{}.viscosity);
}

// The walls' share of W_spiky3 (the near density's table): half the kernel
// at the wall, none from h on, its slope the share's derivative, and less
// than W_spiky2's share away from the wall (W_spiky3 is the narrower).
TEST(FluidSph, TheHalfPlaneShareOfTheNearKernelAndItsSlopeAgree) {
  EXPECT_NEAR(fluid_half_plane_share(0.0, 3), 0.5, 1e-6);
  EXPECT_EQ(fluid_half_plane_share(1.0, 3), 0.0);
  for (double q : {0.05, 0.3, 0.6, 0.9}) {
    const double e = 1e-4;
    const double slope = (fluid_half_plane_share(q + e, 3) - fluid_half_plane_share(q - e, 3)) / (2 * e);
    EXPECT_NEAR(fluid_half_plane_slope(q, 3), slope, 1e-3) << "q = " << q;
    EXPECT_LT(fluid_half_plane_share(q, 3), fluid_half_plane_share(q)) << "q = " << q;
  }
}

// The sph fields as given in a scene file.
TEST(FluidSph, ItsFieldsAreRead) {
  const Scene s = parse_scene(R"({"domain": {"min": [0, 0], "max": [1, 1]}, "material": {"stiffness": 1e4,
    "restitution": 0.5}, "small": {"radius": 0.01, "density": 1000, "particles": [[0.5, 0.5, 0, 0]],
    "fluid": {"solver": "sph", "pressure_stiffness": 900, "near_pressure_stiffness": 3, "viscosity": 0.05}}})",
                              "sph.json");
  ASSERT_TRUE(s.fluid);
  EXPECT_EQ(s.fluid->solver, FluidSolver::sph);
  EXPECT_EQ(s.fluid->pressure_stiffness, 900.0f);
  EXPECT_EQ(s.fluid->near_pressure_stiffness, 3.0f);
  EXPECT_EQ(s.fluid->viscosity, 0.05f);
  EXPECT_STREQ(fluid_solver_name(s.fluid->solver), "sph");
  const SphConstants c = sph_constants(s);
  EXPECT_NEAR(c.sound_speed, 30.0, 1e-9);
  EXPECT_NEAR(c.near_stiffness, 3.0, 1e-9);
}

// A still scene without gravity has no speed to derive k from: k is asked
// for, and once given it also sets the step.
TEST(FluidSph, AStillSceneNeedsAStiffnessAndAGivenStepIsBoundedByTheSoundSpeed) {
  Scene s = free_sph_blob();
  s.source = "still.json";
  try {
    derive_physics(s);
    FAIL() << "no error";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.field(), "small.fluid.pressure_stiffness") << e.what();
    EXPECT_NE(std::string(e.what()).find("still.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("give pressure_stiffness"), std::string::npos) << e.what();
  }
  s.fluid->pressure_stiffness = 100.0f;  // c = 10 m/s
  const double h = 4.0 * s.small_radius;
  EXPECT_NEAR(derive_physics(s).dt, kSphCourant * h / 10.0, 1e-9);
  s.dt = float(1.5 * h / 10.0);
  try {
    derive_physics(s);
    FAIL() << "a step over h / c was taken";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.field(), "dt") << e.what();
    EXPECT_NE(std::string(e.what()).find("h / c"), std::string::npos) << e.what();
  }
  s.dt = float(0.5 * h / 10.0);
  EXPECT_EQ(derive_physics(s).dt, s.dt);
}

// A scene built in code with large particles, and Z-order sorting, are
// refused with the way out.
TEST(FluidSph, LargeParticlesAreRefused) {
  Scene s = free_sph_blob();
  s.source = "blob.json";
  s.dt = 1e-4f;
  s.fluid->pressure_stiffness = 100.0f;
  s.large_density = 500.0f;
  s.large = {{0.3f, 0.3f, 0.0f, 0.0f, 0.02f}};
  for (Mode mode : {Mode::reference, Mode::cpu}) {
    try {
      Simulation sim(s, {mode, ""});
      FAIL() << mode_name(mode) << " ran sph with large particles";
    } catch (const Error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("blob.json"), std::string::npos) << msg;
      EXPECT_NE(msg.find("\"pbf\""), std::string::npos) << msg;
    }
  }
}

// Z-order sorting moves the slots, never the bits: the sph solver's sums
// are gathers in cell order, ascending id within a cell, as the pbf
// solver's (docs/execution.md, "Z-order sorting"). The cpu mode sorted,
// incrementally or fully, against the unsorted reference, by id.
TEST(FluidSph, ZOrderSortingGivesTheUnsortedBitsById) {
  test::expect_cpu_sorting_matches(load_scene(scene_path("dam_break_sph.json")), 60);
}

// One step from the same state stored in shuffled slots: the same state by
// id and the same walls' force (summed in the grid's order, not the slots').
TEST(FluidSph, AStepGivesTheSameBitsWhateverTheSlotOrder) {
  const Scene scene = load_scene(scene_path("dam_break_sph.json"));
  const PhysicsParams physics = derive_physics(scene);
  const std::vector<hs_wall> walls = walls_at(scene, 0.0);
  SphSolver solver(scene, physics);
  SmallState state = initial_small_state(scene), next;
  CellGrid cells;
  StepProfile profile;
  for (int s = 0; s < 40; ++s) {  // the column starts to fall and spread
    ASSERT_EQ(solver.step(state, walls, serial_fluid_dispatch(), next, cells, profile), HS_NO_FAILURE);
    std::swap(state, next);
  }
  ASSERT_EQ(solver.step(state, walls, serial_fluid_dispatch(), next, cells, profile), HS_NO_FAILURE);
  const hs_float2 wall_force = solver.last_wall_force();
  std::vector<std::uint32_t> order;
  const SmallState shuffled = test::shuffled_state(state, 4, order);
  SmallState shuffled_next;
  ASSERT_EQ(solver.step(shuffled, walls, serial_fluid_dispatch(), shuffled_next, cells, profile), HS_NO_FAILURE);
  const hs_float2 shuffled_wall_force = solver.last_wall_force();
  EXPECT_GT(wall_force.y, 0.0f) << "the floor holds the liquid up";
  EXPECT_EQ(std::memcmp(&wall_force, &shuffled_wall_force, sizeof wall_force), 0)
      << wall_force.y << " N against " << shuffled_wall_force.y << " N";
  test::expect_same_bits_by_order(shuffled_next, next, order);
}

// The report's fluid.relative_density (Simulation::fluid_relative_density)
// is the sph solver's own rho_i / rho0' for an sph scene, by id.
TEST(FluidSph, TheReportedRelativeDensityIsTheSphSolvers) {
  const Scene scene = load_scene(scene_path("hydrostatic_sph.json"));
  Simulation sim(scene, {Mode::cpu, "", 2, true, SortMode::full});  // sorted: the slots are not the ids
  test::run(sim, 20);
  const std::vector<float> reported = sim.fluid_relative_density();
  SmallState state;  // in id order
  for (int id = 0; id < int(scene.small.size()); ++id) {
    const ParticleRecord r = sim.small_particle(id);
    state.position.push_back({r.x, r.y});
    state.velocity.push_back({r.vx, r.vy});
    state.id.push_back(id);
  }
  std::vector<float> expected;
  SphSolver(scene, sim.physics()).relative_density(state, sim.walls_now(), expected);
  ASSERT_EQ(reported.size(), expected.size());
  EXPECT_EQ(std::memcmp(reported.data(), expected.data(), expected.size() * sizeof(float)), 0);
  double mean = 0.0;
  for (float d : reported) mean += d;
  mean /= double(reported.size());
  EXPECT_GT(mean, 0.85) << "the column is near rest density";
  EXPECT_LT(mean, 1.05);
}

// Without walls and gravity a blob with random velocities keeps its
// momentum: every pair term of the pressure and the viscosity is minus its
// partner's, bit for bit.
TEST(FluidSph, MomentumIsConservedWithoutWallsAndGravity) {
  const test::Momentum m = test::run_with_random_velocities(free_sph_blob(), 5);
  EXPECT_NEAR(m.after[0], m.before[0], 1e-4 * m.before[2]);
  EXPECT_NEAR(m.after[1], m.before[1], 1e-4 * m.before[2]);
  EXPECT_LT(m.after[2], m.before[2]) << "the viscosity damps the relative motion";
}

// Particles that leave the domain leave the grid, where no neighbour is
// met: each keeps its own term of the density, so with no walls or gravity
// it flies on at its speed, finite. That term was missing: the density was
// 0 and the step after leaving blew up with NaN.
TEST(FluidSph, ParticlesLeavingTheDomainFlyOn) {
  Scene scene = free_sph_blob();
  scene.fluid->pressure_stiffness = 400.0f;  // nothing falls to derive it from
  const float speed = 0.5f * scene.small_radius / derive_physics(scene).dt;  // half a radius a step
  const int first = int(scene.small.size());
  for (int k = 0; k < 3; ++k)  // 0.1 m apart, beyond h: alone
    scene.small.push_back({scene.domain_max[0] - scene.small_radius, -0.5f + 0.1f * float(k), speed, 0.0f});
  Simulation sim(scene, {Mode::reference, ""});
  int steps = 0;
  while (sim.outside().small_count < 3 && steps < 100) {
    sim.step();
    ++steps;
  }
  ASSERT_EQ(sim.outside().small_count, 3) << "after " << steps << " steps";
  test::run(sim, 5);  // the steps after leaving
  for (int k = 0; k < 3; ++k) {
    const ParticleRecord r = sim.small_particle(first + k);
    EXPECT_GT(r.x, scene.domain_max[0]);
    EXPECT_EQ(r.vx, speed) << "particle " << first + k;
    EXPECT_EQ(r.vy, 0.0f) << "particle " << first + k;
  }
}

// The pool's passes give the reference's bits at 1, 2 and 4 threads.
TEST(FluidSph, CpuMatchesTheReferenceBitForBitAtAnyThreadCount) {
  const Scene scene = load_scene(scene_path("dam_break_sph.json"));
  Simulation reference(scene, {Mode::reference, ""});
  const std::vector<ParticleRecord> expected = test::run(reference, 200);
  for (int threads : {1, 2, 4}) {
    Simulation sim(scene, {Mode::cpu, "", threads});
    EXPECT_EQ(test::first_difference(test::run(sim, 200), expected), "") << threads << " threads";
  }
}

// A column at rest in a tank: within 1 % of rest density inside, and the
// bottom wall carries its weight, rho0 g H per unit width (measured as the
// pbf test FluidValidation.HydrostaticColumnHoldsRestDensityAndItsWeight does).
TEST(FluidSphValidation, HydrostaticColumnHoldsRestDensityAndItsWeight) {
  const Scene scene = load_scene(scene_path("hydrostatic_sph.json"));
  const PhysicsParams physics = derive_physics(scene);
  SphSolver solver(scene, physics);
  const test::Column c = test::settle_column(scene, physics, solver);
  std::printf("sph hydrostatic: mean rho / rho0' - 1 = %.5f over %d particles, bottom force / (rho0 g H W) = %.4f, "
              "fastest %.4f m/s, dt %.3g s\n",
              c.mean_density - 1.0, c.inside, c.bottom_force / c.weight, double(c.fastest), double(physics.dt));
  RecordProperty("mean_density_deviation", std::to_string(c.mean_density - 1.0));
  RecordProperty("bottom_force_ratio", std::to_string(c.bottom_force / c.weight));
  test::expect_column_at_rest(c);
}

// The front of the dam break with sph, Z = x/a at T = t sqrt(2g/a), within
// 10 % of Martin & Moyce for T <= 2.5, at the resolution of the pbf test.
TEST(FluidSphValidation, DamBreakFrontFollowsMartinAndMoyce) {
  const std::vector<test::FrontPoint> front = test::dam_break_front(load_scene(scene_path("dam_break_sph.json")));
  ASSERT_EQ(front.size(), 3u);
  for (const test::FrontPoint& f : front) {
    std::printf("sph dam break: T = %.3f, Z = %.3f, measured %.3f\n", f.T, f.simulated, f.measured);
    EXPECT_LE(std::abs(f.simulated - f.measured) / f.measured, 0.10)
        << "T = " << f.T << ": Z = " << f.simulated << ", measured " << f.measured;
  }
}

}  // namespace
}  // namespace hetsim
