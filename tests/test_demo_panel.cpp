// The wave machine panel's changes to a scene (demos/wavemachine_scene_edits.h):
// each switch starts a simulation both ways, with the step derived anew for
// the new material, and sph's refusals taken out.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "demos/wavemachine_scene_edits.h"
#include "host/errors.h"
#include "host/fluid_sph.h"
#include "host/physics.h"

namespace hetsim::demo {
namespace {

// The default scene: 3,000 liquid particles, 64 large ones, five bodies.
Scene live_scene() { return load_scene(std::string(HETSIM_SOURCE_DIR) + "/scenes/wavemachine_live.json"); }

// The running state after a few steps, as the panel's restarts take it.
Scene running(const Scene& from) {
  Simulation sim(from, {Mode::reference, ""});
  for (int k = 0; k < 3; ++k) sim.step();
  return sim.scene_now();
}

TEST(WavemachineDemo, PanelMaterialSwitchDerivesTheStepBothWays) {
  const Scene as_loaded = live_scene();
  ASSERT_TRUE(as_loaded.fluid && as_loaded.dt);

  Scene grains = running(as_loaded);
  ASSERT_TRUE(grains.dt);  // scene_now fixes the running step
  const float fluid_dt = *grains.dt;
  set_small_material(grains, SmallMaterial::granular, as_loaded);
  EXPECT_FALSE(grains.fluid);
  choose_dt(grains, as_loaded);
  EXPECT_FALSE(grains.dt);
  Simulation granular(grains, {Mode::reference, ""});
  const PhysicsParams& p = granular.physics();
  // The grains' own step: their contact over kDefaultStepsPerContact steps,
  // far shorter than the liquid's Courant step.
  EXPECT_FLOAT_EQ(p.dt, p.contact_time / kDefaultStepsPerContact);
  EXPECT_LT(p.dt, 0.5f * fluid_dt);
  for (int k = 0; k < 3; ++k) granular.step();

  Scene liquid = granular.scene_now();
  set_small_material(liquid, SmallMaterial::fluid, as_loaded);
  choose_dt(liquid, as_loaded);
  ASSERT_TRUE(liquid.fluid);  // the file's material again, and the file's step
  EXPECT_EQ(liquid.fluid->solver, as_loaded.fluid->solver);
  EXPECT_EQ(liquid.fluid->iterations, as_loaded.fluid->iterations);
  EXPECT_EQ(liquid.fluid->viscosity, as_loaded.fluid->viscosity);
  EXPECT_EQ(liquid.dt, as_loaded.dt);
  EXPECT_EQ(liquid.large.size(), as_loaded.large.size());
  EXPECT_EQ(liquid.bodies.size(), as_loaded.bodies.size());
  Simulation fluid(liquid, {Mode::reference, ""});
  EXPECT_FLOAT_EQ(fluid.physics().dt, *as_loaded.dt);
  for (int k = 0; k < 3; ++k) fluid.step();
}

TEST(WavemachineDemo, PanelSphSwitchTakesOutWhatItRefusesAndDerivesItsStep) {
  const Scene as_loaded = live_scene();
  ASSERT_FALSE(as_loaded.large.empty());
  ASSERT_FALSE(as_loaded.bodies.empty());

  Scene sph = running(as_loaded);
  Scene refused = sph;  // sph with the large particles and bodies
  refused.fluid->solver = FluidSolver::sph;
  refused.dt.reset();
  EXPECT_THROW(Simulation(refused, {Mode::reference, ""}), std::exception);

  const Dropped dropped = set_fluid_solver(sph, FluidSolver::sph, as_loaded);
  EXPECT_EQ(dropped.large, as_loaded.large.size());
  EXPECT_EQ(dropped.bodies, as_loaded.bodies.size());
  EXPECT_TRUE(sph.large.empty() && sph.bodies.empty());
  EXPECT_EQ(sph.fluid->solver, FluidSolver::sph);
  EXPECT_EQ(sph.fluid->viscosity, kSphDefaultViscosity);  // sph's alpha, not pbf's XSPH c
  // The pbf step is above sph's h / c: kept, it is refused.
  EXPECT_THROW(Simulation(sph, {Mode::reference, ""}), SceneError);
  choose_dt(sph, as_loaded);
  EXPECT_FALSE(sph.dt);
  Simulation at_g(sph, {Mode::reference, ""});
  const double dt_at_g = at_g.physics().dt;
  EXPECT_NEAR(dt_at_g, sph_constants(sph).default_dt, 1e-6 * dt_at_g);

  // Gravity in sph (not the file's material): the sound speed, and with it
  // the step, follow it (c ~ sqrt(g)).
  Scene lighter = sph;
  set_downward_gravity(lighter, 5.0f);
  choose_dt(lighter, as_loaded);
  EXPECT_FLOAT_EQ(downward_gravity(lighter), 5.0f);
  Simulation at_5(lighter, {Mode::reference, ""});
  EXPECT_FLOAT_EQ(at_5.physics().gravity.y, -5.0f);
  EXPECT_NEAR(at_5.physics().dt / dt_at_g, std::sqrt(9.81 / 5.0), 0.01);

  // Back to pbf a few steps into sph's start, which throws particles at tens
  // of m/s: the file's material, but a step derived for those speeds (the
  // file's would let them move more than a radius a step: a blow-up). The
  // large particles and bodies stay out (a reset brings them back).
  for (int k = 0; k < 3; ++k) at_g.step();
  Scene pbf = at_g.scene_now();
  EXPECT_EQ(set_fluid_solver(pbf, FluidSolver::pbf, as_loaded).large, 0u);
  choose_dt(pbf, as_loaded);
  EXPECT_EQ(pbf.fluid->solver, FluidSolver::pbf);
  EXPECT_EQ(pbf.fluid->viscosity, as_loaded.fluid->viscosity);
  EXPECT_TRUE(pbf.large.empty() && pbf.bodies.empty());
  Simulation back(pbf, {Mode::reference, ""});
  for (int k = 0; k < 10; ++k) back.step();
}

TEST(WavemachineDemo, PanelKeepsTheFilesStepOnlyWhereNoParticleWouldOutrunIt) {
  const Scene as_loaded = live_scene();
  Scene calm = running(as_loaded);
  choose_dt(calm, as_loaded);
  EXPECT_EQ(calm.dt, as_loaded.dt);
  // One particle at 40 m/s: at the file's step it would move 1.6 radii.
  Scene fast = calm;
  fast.small[100].vx = 40.0f;
  Scene kept = fast;
  {
    Simulation sim(kept, {Mode::reference, ""});
    EXPECT_THROW(sim.step(), BlowUpError);
  }
  choose_dt(fast, as_loaded);
  EXPECT_FALSE(fast.dt);
  Simulation sim(fast, {Mode::reference, ""});
  EXPECT_LE(40.0 * sim.physics().dt, 0.5 * fast.small_radius);
  for (int k = 0; k < 10; ++k) sim.step();
}

}  // namespace
}  // namespace hetsim::demo
