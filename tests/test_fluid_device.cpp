// The fluid on the device (host/cl_fluid_pipeline.h, scheduler/fluid_device_step.cpp):
// the gpu and hetero modes give the reference's bits on the fluid scenes,
// whatever the thread count and memory mode; a blow-up on the device keeps
// the last good state; what is still refused says so.
#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "host/errors.h"
#include "host/fluid_sph.h"
#include "host/physics.h"
#include "tests/test_support.h"

namespace hetsim {
namespace {

std::string scene_path(const std::string& name) { return std::string(HETSIM_SOURCE_DIR) + "/scenes/" + name; }

// Every mode against the reference: gpu, hetero shared and copy, cpu, at
// several thread counts.
void expect_every_mode_matches(const Scene& scene, int steps) {
  Simulation reference(scene, {Mode::reference, ""});
  const std::vector<ParticleRecord> expected = test::run(reference, steps);
  {
    Simulation sim(scene, {Mode::gpu, ""});
    EXPECT_EQ(test::first_difference(test::run(sim, steps), expected), "") << "gpu";
  }
  for (int threads : {1, 3}) {
    for (bool shared : {true, false}) {
      Simulation sim(scene, {Mode::hetero, "", threads, shared});
      EXPECT_EQ(test::first_difference(test::run(sim, steps), expected), "")
          << "hetero " << (shared ? "shared" : "copy") << ", " << threads << " threads";
    }
    Simulation cpu(scene, {Mode::cpu, "", threads});
    EXPECT_EQ(test::first_difference(test::run(cpu, steps), expected), "") << "cpu, " << threads << " threads";
  }
}

TEST(FluidDevice, EveryModeGivesTheReferenceBitsOnTheDamBreak) {
  expect_every_mode_matches(load_scene(scene_path("dam_break.json")), 60);
}

TEST(FluidDevice, EveryModeGivesTheReferenceBitsOnTheHydrostaticColumn) {
  expect_every_mode_matches(load_scene(scene_path("hydrostatic.json")), 40);
}

// A small random fluid: a jittered block with random velocities in a box
// whose walls move (a rocking tank), some particles near the walls.
Scene random_fluid_in_a_rocking_tank(FluidSolver solver, float viscosity, unsigned seed) {
  Scene s = test::empty_scene();
  s.small_radius = 0.005f;
  s.fluid = FluidMaterial{};
  s.fluid->solver = solver;
  s.fluid->rest_density = 1000.0f;
  s.fluid->viscosity = viscosity;
  s.gravity = {0.0f, -9.81f};
  s.domain_min = {-0.3f, -0.3f};
  s.domain_max = {0.3f, 0.3f};
  test::add_box(s, -0.2f, -0.2f, 0.2f, 0.2f);
  WallMotion rock;
  rock.rotation_amplitude = 0.2f;
  rock.period = 0.5f;
  s.walls.back().motion = rock;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> jitter(-0.001f, 0.001f), speed(-0.3f, 0.3f);
  const float d = 2.0f * s.small_radius;
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 24; ++i)
      s.small.push_back({-0.19f + d * (float(i) + 0.5f) + jitter(rng), -0.19f + d * (float(j) + 0.5f) + jitter(rng),
                         speed(rng), speed(rng)});
  return s;
}

TEST(FluidDevice, EveryModeGivesTheReferenceBitsOnARandomFluidInARockingTank) {
  expect_every_mode_matches(random_fluid_in_a_rocking_tank(FluidSolver::pbf, 0.05f, 11), 80);
}

// The sph solver in every mode (its kernels: sph_density, sph_force).
TEST(FluidDevice, EveryModeGivesTheReferenceBitsWithTheSphSolver) {
  expect_every_mode_matches(load_scene(scene_path("dam_break_sph.json")), 60);
  expect_every_mode_matches(load_scene(scene_path("hydrostatic_sph.json")), 40);
}

// The sph solver with a random fluid in a rocking tank: the walls' velocity
// enters its viscosity, their motion its wall pressure.
TEST(FluidDevice, EveryModeGivesTheReferenceBitsWithTheSphSolverInARockingTank) {
  expect_every_mode_matches(random_fluid_in_a_rocking_tank(FluidSolver::sph, 0.2f, 13), 80);
}

// The sph solver's passes fill the density and force phases in every mode,
// from the host's timers or the device's events.
TEST(FluidDevice, TheSphSolverFillsItsPhasesInEveryMode) {
  const Scene scene = load_scene(scene_path("dam_break_sph.json"));
  for (Mode mode : {Mode::reference, Mode::cpu, Mode::gpu, Mode::hetero}) {
    Simulation sim(scene, {mode, ""});
    test::run(sim, 3);
    const StepProfile& p = sim.last_profile();
    for (Phase phase : {Phase::grid_build, Phase::fluid_density, Phase::fluid_force})
      EXPECT_GT(p[phase], 0.0) << mode_name(mode) << ": " << name_of(phase);
    for (Phase phase : {Phase::fluid_correction, Phase::fluid_viscosity, Phase::small_collision})
      EXPECT_EQ(p[phase], 0.0) << mode_name(mode) << ": " << name_of(phase);
    EXPECT_NE(sim.description().find("force-based SPH"), std::string::npos) << sim.description();
  }
}

// A too-fast particle stops the device run with its id, keeping the state
// before the step, as in the cpu mode.
TEST(FluidDevice, ATooFastParticleStopsTheDeviceRunAndKeepsTheLastGoodState) {
  for (const char* name : {"hydrostatic.json", "hydrostatic_sph.json"}) {  // pbf, then sph
    Scene s = load_scene(scene_path(name));
    const float dt = derive_physics(s).dt;
    // Given dt and k: the defaults would follow the fast particle's speed.
    s.dt = dt;
    if (s.fluid->solver == FluidSolver::sph) s.fluid->pressure_stiffness = float(sph_constants(s).stiffness);
    s.small[5].vx = 3.0f * s.small_radius / dt;
    for (Mode mode : {Mode::reference, Mode::gpu, Mode::hetero}) {
      Simulation sim(s, {mode, ""});
      const float x = sim.small_particle(5).x;
      try {
        sim.step();
        FAIL() << name << ", " << mode_name(mode) << ": no blow-up detected";
      } catch (const BlowUpError& e) {
        EXPECT_EQ(e.id(), 5) << name << ", " << mode_name(mode);
        EXPECT_NE(std::string(e.what()).find("fluid particle may move at most its radius"), std::string::npos)
            << e.what();
      }
      EXPECT_EQ(sim.steps_taken(), 0);
      EXPECT_EQ(sim.small_particle(5).x, x);
    }
  }
}

}  // namespace
}  // namespace hetsim
