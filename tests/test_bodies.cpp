// Rigid bodies (Box2D) coupled to the particles: buoyancy, the impulse the
// two sides exchange, every mode bit for bit, and the scene format's checks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include <random>

#include "host/fixed_point.h"
#include "host/errors.h"
#include "scheduler/step_common.h"
#include "tests/test_support.h"

namespace hetsim {
namespace {

TEST(Bodies, DiskShapeContactsGiveTheNormalAndSeparation) {
  const hs_body_shape square = test::unit_square();
  hs_float2 n{};
  float sep = 0.0f;
  ASSERT_TRUE(hs_shape_contact(&square, {1.5f, 0.0f}, 1.0f, &n, &sep));  // face
  EXPECT_FLOAT_EQ(n.x, -1.0f);
  EXPECT_FLOAT_EQ(n.y, 0.0f);
  EXPECT_FLOAT_EQ(sep, 0.5f);
  ASSERT_TRUE(hs_shape_contact(&square, {1.5f, 1.5f}, 1.0f, &n, &sep));  // vertex
  EXPECT_NEAR(n.x, -std::sqrt(0.5f), 1e-6f);
  EXPECT_NEAR(n.y, -std::sqrt(0.5f), 1e-6f);
  EXPECT_NEAR(sep, std::sqrt(0.5f), 1e-6f);
  ASSERT_TRUE(hs_shape_contact(&square, {0.5f, 0.2f}, 0.1f, &n, &sep));  // centre inside
  EXPECT_FLOAT_EQ(n.x, -1.0f);
  EXPECT_FLOAT_EQ(sep, -0.5f);
  EXPECT_FALSE(hs_shape_contact(&square, {2.1f, 0.0f}, 1.0f, &n, &sep));
  EXPECT_FALSE(hs_shape_contact(&square, {1.75f, 1.75f}, 1.0f, &n, &sep));  // inside the face bands, past the vertex
  hs_body_shape circle{};
  circle.radius = 1.0f;
  ASSERT_TRUE(hs_shape_contact(&circle, {0.0f, 1.5f}, 1.0f, &n, &sep));
  EXPECT_FLOAT_EQ(n.y, -1.0f);
  EXPECT_FLOAT_EQ(sep, 0.5f);
  EXPECT_FALSE(hs_shape_contact(&circle, {0.0f, 2.0f}, 1.0f, &n, &sep));
}

TEST(Bodies, FixedPointSumsCarryAcrossWordsInAnyOrder) {
  std::mt19937_64 rng(3);
  std::vector<hs_long> values;
  for (int i = 0; i < 2000; ++i) values.push_back(hs_long(rng()) >> (rng() % 40));  // both signs, all sizes
  unsigned int forward[2] = {0, 0}, backward[2] = {0, 0};
  std::uint64_t expected = 0;
  for (hs_long v : values) {
    hs_fixed_add(forward, v);
    expected += std::uint64_t(v);
  }
  for (auto it = values.rbegin(); it != values.rend(); ++it) hs_fixed_add(backward, *it);
  EXPECT_EQ(forward[0], backward[0]);
  EXPECT_EQ(forward[1], backward[1]);
  EXPECT_EQ(forward[0], unsigned(expected));
  EXPECT_EQ(forward[1], unsigned(expected >> 32));
  EXPECT_EQ(fixed_value(forward, 1.0f), double(std::int64_t(expected)));
}

// A 1 m wide container with a bed of frictionless small particles, its
// surface at about y = -0.08 (bulk areal density about 800 kg/m^2), and two
// boxes dropped onto it from 6 cm above: one of `light` density, one of
// `heavy` density. (A body buried in a resting bed stays where it is, light
// or not: a jammed granular bed bears loads up to its yield stress, so the
// test drops the bodies in, where they push the grains aside.)
std::string bed_scene(float light, float heavy) {
  return R"({
    "domain": {"min": [-0.6, -0.6], "max": [0.6, 1.0]},
    "gravity": [0, -9.81],
    "material": {"stiffness": 2e4, "restitution": 0.3, "friction": 0.0},
    "walls": [{"segments": [[-0.5, -0.5, 0.5, -0.5], [0.5, -0.5, 0.5, 0.6], [-0.5, 0.6, -0.5, -0.5]]}],
    "bodies": [
      {"shape": "box", "size": [0.16, 0.08], "position": [-0.2, 0.02], "density": )" +
         std::to_string(light) + R"(},
      {"shape": "box", "size": [0.16, 0.08], "position": [0.2, 0.02], "density": )" + std::to_string(heavy) + R"(}
    ],
    "small": {"radius": 0.005, "density": 1000,
              "fills": [{"rect": [-0.495, -0.495, 0.495, -0.08], "spacing": 0.0102, "jitter": 0.3}]}
  })";
}

// The bed's surface: the 99th percentile of the small particles' tops (the
// top layer holds about 2.5% of them).
float bed_surface(Simulation& sim) {
  std::vector<float> tops;
  for (const ParticleRecord& p : sim.particles())
    if (p.group == Group::small) tops.push_back(p.y + p.radius);
  std::sort(tops.begin(), tops.end());
  return tops[tops.size() * 99 / 100];
}

TEST(Bodies, ALightBodyFloatsAndAHeavyOneSinks) {
  const Scene scene = parse_scene(bed_scene(300.0f, 3000.0f), "<bed>");
  Simulation sim(scene, {Mode::cpu, ""});
  for (int i = 0; i < 12000; ++i) sim.step();  // about 1 s
  const float surface = bed_surface(sim), height = 0.08f;
  const auto bodies = sim.bodies();
  // Density 300 against a bulk of about 800: some 40% of it under the
  // surface; 3000: down to the bottom of the 0.36 m bed.
  EXPECT_GT(bodies[0].centre[1], surface - 0.25f * height) << "surface " << surface;
  EXPECT_LT(bodies[1].centre[1], surface - 0.2f) << "surface " << surface;
  EXPECT_LT(bodies[1].centre[1], -0.35f);
  for (const BodyRecord& b : bodies) EXPECT_LT(std::hypot(b.velocity[0], b.velocity[1]), 0.2f);
}

// No gravity, no walls: a box flung at 2 m/s into a block of small and
// large particles at rest.
std::string impact_scene() {
  return R"({
    "domain": {"min": [-1, -1], "max": [1, 1]},
    "material": {"stiffness": 2e4, "restitution": 0.5, "friction": 0.3},
    "bodies": [{"shape": "polygon", "vertices": [[-0.06, -0.05], [0.08, -0.04], [0.07, 0.06], [-0.05, 0.05]],
                "position": [-0.5, 0.03], "velocity": [2, 0], "angular_velocity_deg": 90, "density": 2000}],
    "small": {"radius": 0.005, "density": 1000,
              "fills": [{"rect": [-0.3, -0.2, 0.1, 0.2], "spacing": 0.0105, "jitter": 0.3}]},
    "large": {"density": 1000, "particles": [[0.0, 0.0, 0, 0, 0.03], [-0.1, -0.12, 0, 0, 0.02]]}
  })";
}

TEST(Bodies, TheImpulseExchangedBetweenParticlesAndABodyBalances) {
  const Scene scene = parse_scene(impact_scene(), "<impact>");
  for (Mode mode : {Mode::cpu, Mode::hetero}) {
    Simulation sim(scene, {mode, ""});
    const BodyRecord body0 = sim.bodies()[0];
    const std::array<double, 2> particles0 = sim.momentum();
    double impulse[2] = {0.0, 0.0}, angular_impulse = 0.0;
    for (int i = 0; i < 3000; ++i) {
      sim.step();
      const std::array<double, 3> r = sim.body_reaction(0);
      impulse[0] += r[0] * sim.physics().dt;
      impulse[1] += r[1] * sim.physics().dt;
      angular_impulse += r[2] * sim.physics().dt;
    }
    const BodyRecord body1 = sim.bodies()[0];
    const std::array<double, 2> particles1 = sim.momentum();
    const double j = std::hypot(impulse[0], impulse[1]);
    ASSERT_GT(j, 0.3 * body0.mass * 2.0) << "the box must really hit the particles";
    for (int axis = 0; axis < 2; ++axis) {
      // What the particles lost, the body received, and Box2D turned it into momentum.
      EXPECT_NEAR(particles1[std::size_t(axis)] - particles0[std::size_t(axis)], -impulse[axis], 1e-3 * j) << mode_name(mode);
      EXPECT_NEAR(body1.mass * (body1.velocity[std::size_t(axis)] - body0.velocity[std::size_t(axis)]), impulse[axis], 1e-3 * j)
          << mode_name(mode);
    }
    EXPECT_NEAR(body1.inertia * (body1.angular_velocity - body0.angular_velocity), angular_impulse,
                1e-3 * std::fabs(angular_impulse) + 1e-9) << mode_name(mode);
  }
}

std::string first_body_difference(const std::vector<BodyRecord>& a, const std::vector<BodyRecord>& b) {
  if (a.size() != b.size()) return "body counts differ";
  for (std::size_t i = 0; i < a.size(); ++i) {
    const float x[] = {a[i].position[0], a[i].position[1], a[i].angle, a[i].velocity[0], a[i].velocity[1], a[i].angular_velocity};
    const float y[] = {b[i].position[0], b[i].position[1], b[i].angle, b[i].velocity[0], b[i].velocity[1], b[i].angular_velocity};
    if (std::memcmp(x, y, sizeof x) != 0) return "body " + std::to_string(i) + " differs";
  }
  return "";
}

TEST(Bodies, EveryModeMatchesTheReferenceBitForBit) {
  const Scene scene = test::tank_with_bodies();
  Simulation reference(scene, {Mode::reference, ""});
  std::vector<std::vector<ParticleRecord>> expected;
  std::vector<std::vector<BodyRecord>> expected_bodies;
  for (int chunk = 0; chunk < 4; ++chunk) {
    expected.push_back(test::run(reference, 100));
    expected_bodies.push_back(reference.bodies());
  }
  ASSERT_GT(std::fabs(expected_bodies.back()[0].velocity[1]) + std::fabs(expected_bodies.back()[0].angular_velocity), 0.0f);
  struct Case {
    Mode mode;
    bool shared;
    int threads;
    SortMode sort;
  };
  for (const Case c : {Case{Mode::hetero, true, 0, SortMode::incremental}, Case{Mode::hetero, false, 1, SortMode::off},
                       Case{Mode::gpu, true, 0, SortMode::off}, Case{Mode::cpu, true, 0, SortMode::incremental},
                       Case{Mode::cpu, true, 1, SortMode::off}}) {
    Simulation sim(scene, {c.mode, "", c.threads, c.shared, c.sort});
    for (int chunk = 0; chunk < 4; ++chunk) {
      ASSERT_EQ(test::first_difference(test::run(sim, 100), expected[std::size_t(chunk)]), "")
          << mode_name(c.mode) << " after " << (chunk + 1) * 100 << " steps";
      ASSERT_EQ(first_body_difference(sim.bodies(), expected_bodies[std::size_t(chunk)]), "")
          << mode_name(c.mode) << " after " << (chunk + 1) * 100 << " steps";
    }
  }
}

TEST(Bodies, TheTankFollowsItsMotionOnTheMotorisedJoint) {
  const Scene scene = test::tank_with_bodies();
  Simulation sim(scene, {Mode::cpu, ""});
  for (int i = 0; i < 400; ++i) sim.step();
  // The walls where the Box2D body has them, against the prescribed motion.
  const std::vector<hs_wall> expected = walls_at(scene, sim.time());
  const std::vector<hs_wall> actual = sim.walls_now();
  ASSERT_EQ(actual.size(), expected.size());
  for (std::size_t w = 0; w < expected.size(); ++w) {
    EXPECT_NEAR(actual[w].ax, expected[w].ax, 1e-4f);
    EXPECT_NEAR(actual[w].ay, expected[w].ay, 1e-4f);
    // Box2D's rate is the last step's secant, the motion's the tangent: O(dt) apart.
    EXPECT_NEAR(actual[w].angular_velocity, expected[w].angular_velocity, 2e-3f * std::fabs(expected[w].angular_velocity));
  }
  EXPECT_GT(std::fabs(expected[0].angular_velocity), 0.1f);
}

TEST(Bodies, ThePointerStirsAndADraggedParticleFollowsInEveryMode) {
  // A scene without bodies (dt 2e-5 s): the pointer brings Box2D in.
  const Scene scene = test::random_scene(5, 2500, 20, true, 0.2f);
  const int steps = 3000;  // 0.06 s
  const float speed_per_step = 2.0f * 2e-5f;  // the target moves at 2 m/s
  std::vector<std::vector<ParticleRecord>> results;
  for (Mode mode : {Mode::reference, Mode::cpu, Mode::hetero, Mode::gpu}) {
    Simulation sim(scene, {mode, ""});
    test::run(sim, 20);
    const std::vector<ParticleRecord> before = sim.particles();
    const ParticleRecord start = sim.large_particle(3);
    const std::array<float, 2> target{start.x + 0.02f, start.y + 0.01f};
    sim.drag_large(3, target);
    for (int i = 0; i < steps; ++i) {
      sim.set_pointer(std::array<float, 2>{-0.3f + speed_per_step * float(i), 0.0f}, 0.05f);
      sim.step();
    }
    const std::vector<ParticleRecord> after = sim.particles();
    const ParticleRecord dragged = sim.large_particle(3);
    ASSERT_TRUE(sim.pointer());
    const std::array<float, 2> pointer = *sim.pointer();
    // It lags its target by speed * kPointerLag = 6 cm.
    EXPECT_NEAR(pointer[0], -0.3f + speed_per_step * float(steps) - 0.06f, 0.01f) << mode_name(mode);
    EXPECT_LT(std::hypot(dragged.x - target[0], dragged.y - target[1]), 0.01f) << mode_name(mode);
    // No small particle is left inside the swept pointer.
    for (const ParticleRecord& p : after) {
      if (p.group != Group::small) continue;
      EXPECT_GE(std::hypot(p.x - pointer[0], p.y - pointer[1]), 0.05f) << "small " << p.id << " inside the pointer";
    }
    sim.set_pointer(std::nullopt, 0.05f);
    sim.drag_large(-1, std::nullopt);
    EXPECT_FALSE(sim.pointer());
    test::run(sim, 10);
    results.push_back(sim.particles());
  }
  for (std::size_t m = 1; m < results.size(); ++m) EXPECT_EQ(test::first_difference(results[m], results[0]), "") << m;
}

}  // namespace
}  // namespace hetsim
