// The OpenCL pipeline against the reference, step by step, bit for bit.
//
// Bitwise is achievable because both sides run the same shared functions with
// no contraction, correctly rounded sqrt/division, and a fixed summation
// order (cells in row order, particles ascending within a cell), so a
// tolerance would only hide bugs.
#include <gtest/gtest.h>

#include "tests/test_support.h"

namespace hetsim {
namespace {

struct Case {
  std::uint32_t seed;
  int small, large;
  bool walls;
  float friction;
};

class GpuMatchesReference : public ::testing::TestWithParam<Case> {};

TEST_P(GpuMatchesReference, BitIdenticalOverHundredsOfSteps) {
  const Case c = GetParam();
  const Scene scene = test::random_scene(c.seed, c.small, c.large, c.walls, c.friction);
  Simulation gpu(scene, {Mode::gpu, ""});
  Simulation reference(scene, {Mode::reference, ""});
  const std::vector<ParticleRecord> initial = reference.particles();
  for (int chunk = 0; chunk < 6; ++chunk) {
    const auto a = test::run(gpu, 50);
    const auto b = test::run(reference, 50);
    ASSERT_EQ(test::first_difference(a, b), "") << "after " << (chunk + 1) * 50 << " steps";
  }
  // The run did something: particles moved and collided.
  EXPECT_NE(test::first_difference(initial, reference.particles()), "");
  EXPECT_NE(gpu.kinetic_energy(), 0.0);
}

INSTANTIATE_TEST_SUITE_P(RandomScenes, GpuMatchesReference,
                         ::testing::Values(Case{1, 2000, 0, true, 0.0f}, Case{2, 3000, 20, true, 0.2f},
                                           Case{3, 1500, 60, false, 0.5f}, Case{4, 4000, 5, true, 0.0f},
                                           Case{5, 500, 100, true, 0.3f}),
                         [](const auto& test_info) {
                           const Case& c = test_info.param;
                           return "seed" + std::to_string(c.seed) + "_" + std::to_string(c.small) + "small_" +
                                  std::to_string(c.large) + "large";
                         });

TEST(Ids, ParticlesComeBackInIdOrderWithTheirRadii) {
  const Scene scene = test::random_scene(9, 300, 12);
  Simulation sim(scene, {Mode::gpu, ""});
  test::run(sim, 20);
  const auto& all = sim.particles();
  ASSERT_EQ(all.size(), scene.small.size() + scene.large.size());
  for (std::size_t i = 0; i < scene.small.size(); ++i) {
    EXPECT_EQ(all[i].group, Group::small);
    EXPECT_EQ(all[i].id, int(i));
    EXPECT_EQ(all[i].radius, scene.small_radius);
  }
  for (std::size_t i = 0; i < scene.large.size(); ++i) {
    const ParticleRecord& p = all[scene.small.size() + i];
    EXPECT_EQ(p.group, Group::large);
    EXPECT_EQ(p.id, int(i));
    EXPECT_EQ(p.radius, scene.large[i].radius);
  }
  EXPECT_EQ(sim.small_particle(17).x, all[17].x);
  EXPECT_EQ(sim.large_particle(3).y, all[scene.small.size() + 3].y);
  EXPECT_THROW(sim.small_particle(int(scene.small.size())), Error);
  EXPECT_THROW(sim.large_particle(-1), Error);
}

}  // namespace
}  // namespace hetsim
