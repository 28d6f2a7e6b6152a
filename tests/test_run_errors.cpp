// Runs that go wrong: blow-ups are caught with the step, group, id and a
// hint, keeping the last good state; particles leaving the domain are
// reported; a scene too big for the device is refused.
#include <gtest/gtest.h>

#include "host/cl_runtime.h"
#include "host/cl_small_pipeline.h"
#include "host/errors.h"
#include "tests/test_support.h"

namespace hetsim {
namespace {

class RunErrors : public ::testing::TestWithParam<Mode> {};

TEST_P(RunErrors, TooFastParticleStopsTheRunAndKeepsTheLastGoodState) {
  Scene s = test::empty_scene();
  s.small = {{0.0f, 0.0f, 0.0f, 0.0f}, {0.3f, 0.0f, 0.0f, 0.0f}, {-0.3f, 0.0f, 0.0f, 0.0f}};
  s.large = {{0.5f, 0.5f, 0.0f, 0.0f, 0.05f}};
  s.gravity = {0.0f, -9.81f};
  // Particle 2 crosses more than its radius in its first step.
  Scene fast = s;
  fast.small[2].vx = 1.5f * fast.small_radius / derive_physics(fast).dt;
  Simulation blowing(fast, {GetParam(), ""});
  try {
    blowing.step();
    FAIL() << "no blow-up detected";
  } catch (const BlowUpError& e) {
    EXPECT_EQ(e.step(), 0);
    EXPECT_EQ(e.group(), Group::small);
    EXPECT_EQ(e.id(), 2);
    EXPECT_FALSE(e.non_finite());
    const std::string message = e.what();
    EXPECT_NE(message.find("step 0"), std::string::npos) << message;
    EXPECT_NE(message.find("small particle 2"), std::string::npos) << message;
    EXPECT_NE(message.find("dt ="), std::string::npos) << message;
    EXPECT_NE(message.find("stiffness"), std::string::npos) << message;
  }
  // The last good state is the initial one, untouched.
  EXPECT_EQ(blowing.steps_taken(), 0);
  EXPECT_EQ(blowing.small_particle(2).x, fast.small[2].x);
  EXPECT_EQ(blowing.small_particle(2).vx, fast.small[2].vx);
}

TEST_P(RunErrors, OverlapExplosionOfALargeParticleIsCaught) {
  Scene s = test::empty_scene();
  s.material.stiffness = 1e5f;
  // Two large disks almost on top of each other: the spring throws them apart.
  s.large = {{0.0f, 0.0f, 0.0f, 0.0f, 0.05f}, {0.001f, 0.0f, 0.0f, 0.0f, 0.002f}};
  s.dt = derive_physics(s).dt_limit * 0.9f;
  Simulation sim(s, {GetParam(), ""});
  try {
    for (int i = 0; i < 100; ++i) sim.step();
    FAIL() << "no blow-up detected";
  } catch (const BlowUpError& e) {
    EXPECT_EQ(e.group(), Group::large);
    EXPECT_EQ(e.id(), 1);
    EXPECT_EQ(sim.steps_taken(), e.step());
  }
}

TEST_P(RunErrors, ParticleLeavingTheDomainIsReported) {
  Scene s = test::empty_scene();
  s.small = {{0.0f, 0.0f, 0.0f, 0.0f}, {0.98f, 0.0f, 5.0f, 0.0f}, {0.0f, 0.5f, 0.0f, 0.0f}};
  s.large = {{-0.985f, 0.0f, -5.0f, 0.0f, 0.02f}};
  s.dt = 1e-4f;
  Simulation sim(s, {GetParam(), ""});
  sim.step();
  EXPECT_EQ(sim.outside().small_count, 0);
  int steps = 0;
  while (sim.outside().small_count == 0 && steps < 200) {
    sim.step();
    ++steps;
  }
  EXPECT_EQ(sim.outside().small_count, 1);
  EXPECT_EQ(sim.outside().first_small_id, 1);
  EXPECT_EQ(sim.outside().large_count, 1);
  EXPECT_EQ(sim.outside().first_large_id, 0);
  // Never clamped: it keeps its course beyond the domain.
  for (int i = 0; i < 50; ++i) sim.step();
  EXPECT_GT(sim.small_particle(1).x, 1.0f);
  EXPECT_FLOAT_EQ(sim.small_particle(1).vx, 5.0f);
}

INSTANTIATE_TEST_SUITE_P(Modes, RunErrors, ::testing::Values(Mode::hetero, Mode::gpu, Mode::cpu, Mode::reference),
                         [](const auto& test_info) { return std::string(mode_name(test_info.param)); });

TEST(RunErrors, MoreSmallParticlesThanTheDeviceHoldsIsRefused) {
  DeviceInfo small_device = select_device("");
  small_device.global_memory = 1 << 20;  // pretend 1 MiB
  Scene s = test::random_scene(3, 40000, 0);
  s.source = "big.json";
  try {
    check_device_memory(s, small_device);
    FAIL() << "accepted";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.field(), "small");
    EXPECT_NE(std::string(e.what()).find("big.json"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("40000"), std::string::npos);
  }
  EXPECT_NO_THROW(check_device_memory(s, select_device("")));
}

TEST(RunErrors, DomainTooFineForTheGridIsRefused) {
  Scene s = test::empty_scene();
  s.small_radius = 1e-6f;
  s.small = {{0.0f, 0.0f, 0.0f, 0.0f}, {0.5f, 0.0f, 0.0f, 0.0f}};
  try {
    Simulation sim(s, {Mode::reference, ""});
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_EQ(e.field(), "domain");
  }
}

}  // namespace
}  // namespace hetsim
