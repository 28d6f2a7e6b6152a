// The contact model's physics: restitution of head-on collisions for every
// pair kind at mass ratios up to 2,500, momentum conservation, and the time
// step's limits. Each runs in both modes.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "host/errors.h"
#include "host/physics.h"
#include "host/scene.h"
#include "tests/test_support.h"

namespace hetsim {
namespace {

class EachMode : public ::testing::TestWithParam<Mode> {};

// Steps until the contact between records a and b (b < 0: a and the wall at
// x = 0) is over, then returns -v_rel(after) / v_rel(before) along x.
double measured_restitution(Simulation& sim, std::size_t a, int b) {
  auto relative_velocity = [&](const std::vector<ParticleRecord>& p) {
    return b < 0 ? -double(p[a].vx) : double(p[std::size_t(b)].vx) - double(p[a].vx);
  };
  auto gap = [&](const std::vector<ParticleRecord>& p) {
    if (b < 0) return -double(p[a].x) - double(p[a].radius);
    const ParticleRecord& q = p[std::size_t(b)];
    return std::hypot(double(q.x) - p[a].x, double(q.y) - p[a].y) - p[a].radius - q.radius;
  };
  const double before = relative_velocity(sim.particles());
  for (int i = 0; i < 4000; ++i) {
    for (int k = 0; k < 10; ++k) sim.step();
    const auto& p = sim.particles();
    if (relative_velocity(p) * before < 0.0 && gap(p) > 0.0) return -relative_velocity(p) / before;
  }
  ADD_FAILURE() << "the contact never ended";
  return 0.0;
}

class Restitution : public ::testing::TestWithParam<std::tuple<Mode, float>> {};

// Head-on collisions: small-small, small-large and large-large at a mass
// ratio of 2,500 (radius ratio 50), and a disk against a wall.
TEST_P(Restitution, HeadOnCollisionsReboundWithTheMaterialsRestitution) {
  // Not a structured binding: clang before 16 cannot capture one in the lambda.
  const Mode mode = std::get<0>(GetParam());
  const float e = std::get<1>(GetParam());
  const float r = 0.004f;
  auto within_2_percent = [&](double measured, const char* what) {
    EXPECT_NEAR(measured, e, 0.02 * e) << what << " at e = " << e << " in " << mode_name(mode);
  };
  {  // small-small, equal masses
    Scene s = test::empty_scene(e);
    s.small_radius = r;
    s.small = {{-0.02f, 0.0f, 1.0f, 0.0f}, {0.02f, 0.0f, -1.0f, 0.0f}};
    Simulation sim(s, {mode, ""});
    within_2_percent(measured_restitution(sim, 0, 1), "small-small");
  }
  {  // small-large, mass ratio 2,500
    Scene s = test::empty_scene(e);
    s.small_radius = r;
    s.small = {{-0.21f, 0.0f, 1.0f, 0.0f}};
    s.large = {{0.0f, 0.0f, 0.0f, 0.0f, 50.0f * r}};
    Simulation sim(s, {mode, ""});
    within_2_percent(measured_restitution(sim, 0, 1), "small-large (mass ratio 2500)");
  }
  {  // large-large, mass ratio 2,500
    Scene s = test::empty_scene(e);
    s.small_radius = 0.0f;
    s.small_density = 0.0f;
    s.large = {{-0.21f, 0.0f, 1.0f, 0.0f, r}, {0.0f, 0.0f, 0.0f, 0.0f, 50.0f * r}};
    Simulation sim(s, {mode, ""});
    within_2_percent(measured_restitution(sim, 0, 1), "large-large (mass ratio 2500)");
  }
  {  // small disk against a static wall
    Scene s = test::empty_scene(e);
    s.small_radius = r;
    s.small = {{-0.01f, 0.0f, 1.0f, 0.0f}};
    s.walls.push_back(WallGroup{{Segment{{0.0f, -0.5f}, {0.0f, 0.5f}}}, std::nullopt});
    Simulation sim(s, {mode, ""});
    within_2_percent(measured_restitution(sim, 0, -1), "small-wall");
  }
  {  // large disk against a static wall
    Scene s = test::empty_scene(e);
    s.small_radius = 0.0f;
    s.large = {{-0.21f, 0.0f, 1.0f, 0.0f, 50.0f * r}};
    s.walls.push_back(WallGroup{{Segment{{0.0f, -0.5f}, {0.0f, 0.5f}}}, std::nullopt});
    Simulation sim(s, {mode, ""});
    within_2_percent(measured_restitution(sim, 0, -1), "large-wall");
  }
}

INSTANTIATE_TEST_SUITE_P(ModesAndCoefficients, Restitution,
                         ::testing::Combine(::testing::Values(Mode::hetero, Mode::gpu, Mode::cpu, Mode::reference),
                                            ::testing::Values(0.2f, 0.5f, 0.8f, 1.0f)),
                         [](const auto& test_info) {
                           return std::string(mode_name(std::get<0>(test_info.param))) + "_e" +
                                  std::to_string(int(std::get<1>(test_info.param) * 100.0f + 0.5f));
                         });

TEST_P(EachMode, MomentumIsConservedWithoutWallsAndGravity) {
  Scene s = test::random_scene(11, 2500, 40, /*walls=*/false, /*friction=*/0.3f);
  s.gravity = {0.0f, 0.0f};
  Simulation sim(s, {GetParam(), ""});
  const std::array<double, 2> p0 = sim.momentum();
  const double e0 = sim.kinetic_energy();
  double scale = 0.0;  // sum of |m v|: the size rounding errors are relative to
  for (const ParticleRecord& p : sim.particles()) {
    const double m = p.group == Group::small ? sim.physics().small_mass : sim.physics().large_mass[std::size_t(p.id)];
    scale += m * std::hypot(double(p.vx), double(p.vy));
  }
  for (int i = 0; i < 400; ++i) sim.step();
  const std::array<double, 2> p1 = sim.momentum();
  EXPECT_NEAR(p1[0], p0[0], 1e-5 * scale);
  EXPECT_NEAR(p1[1], p0[1], 1e-5 * scale);
  EXPECT_LT(sim.kinetic_energy(), e0);  // collisions happened and dissipated energy
}

TEST_P(EachMode, DtAboveTheStabilityLimitIsRefusedNamingTheLimit) {
  Scene s = test::empty_scene(0.5f);
  s.small = {{0.0f, 0.0f, 0.0f, 0.0f}, {0.5f, 0.0f, 0.0f, 0.0f}};
  const PhysicsParams p = derive_physics(s);
  EXPECT_FLOAT_EQ(p.dt, p.contact_time / kDefaultStepsPerContact);
  EXPECT_LT(p.dt, p.dt_limit);
  s.dt = p.dt_limit * 1.01f;
  try {
    Simulation sim(s, {GetParam(), ""});
    FAIL() << "dt above the limit was accepted";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.field(), "dt");
    char limit[32];
    std::snprintf(limit, sizeof limit, "%.6g s", double(p.dt_limit));
    EXPECT_NE(std::string(e.what()).find(limit), std::string::npos) << e.what();
  }
  s.dt = p.dt_limit * 0.99f;
  EXPECT_NO_THROW(Simulation(s, {GetParam(), ""}));
}

INSTANTIATE_TEST_SUITE_P(Modes, EachMode, ::testing::Values(Mode::hetero, Mode::gpu, Mode::cpu, Mode::reference),
                         [](const auto& test_info) { return std::string(mode_name(test_info.param)); });

TEST(Physics, DampingRatioGivesTheRestitutionAnalytically) {
  for (double e : {0.1, 0.5, 0.9}) {
    const double zeta = damping_ratio_for_restitution(e);
    EXPECT_NEAR(std::exp(-zeta * M_PI / std::sqrt(1.0 - zeta * zeta)), e, 1e-12);
  }
  EXPECT_EQ(damping_ratio_for_restitution(1.0), 0.0);
  EXPECT_EQ(damping_ratio_for_restitution(0.0), 1.0);
}

TEST(Physics, RockingWallsFollowTheirMotion) {
  Scene s = test::empty_scene();
  test::add_box(s, -1.0f, -0.5f, 1.0f, 0.5f);
  WallMotion rock;
  rock.rotation_amplitude = float(M_PI / 12);  // 15 degrees
  rock.period = 4.0f;
  s.walls[0].motion = rock;
  const auto at_rest = walls_at(s, 0.0);
  const auto quarter = walls_at(s, 1.0);  // peak of the sine
  EXPECT_FLOAT_EQ(at_rest[0].ay, -0.5f);
  EXPECT_NEAR(at_rest[0].angular_velocity, M_PI / 12 * 2 * M_PI / 4, 1e-6);
  EXPECT_NEAR(std::atan2(quarter[0].by - quarter[0].ay, quarter[0].bx - quarter[0].ax), M_PI / 12, 1e-6);
  EXPECT_NEAR(quarter[0].angular_velocity, 0.0, 1e-6);
}

// Issue 15, D2: the restitution calibration integrated a collision of about
// pi / (omega dt) steps, 60 times over, and cast 50 pi / (omega dt) to long
// long (undefined behaviour once it overflows, for dt <= 1e-20).
TEST(Physics, CalibrationBelowTheIntegratedFloorIsFirstOrderAndMeetsItAtTheFloor) {
  const double floor = kMinIntegratedOmegaDt;
  for (double e : {0.01, 0.1, 0.5, 0.9, 0.99}) {
    SCOPED_TRACE(e);
    const double zeta = damping_ratio_for_restitution(e);
    const double at_floor = calibrated_damping_ratio(e, floor);
    // Continuous across the floor, and the analytic ratio as omega dt -> 0.
    EXPECT_NEAR(calibrated_damping_ratio(e, floor * (1 - 1e-9)), at_floor, 1e-12);
    EXPECT_NEAR(calibrated_damping_ratio(e, floor / 2), zeta + (at_floor - zeta) / 2, 1e-15);
    EXPECT_EQ(calibrated_damping_ratio(e, 1e-300), zeta + (at_floor - zeta) * 1e-297);
    EXPECT_EQ(calibrated_damping_ratio(e, 0.0), zeta);
    // First order above the floor too: what the form predicts at 2x the
    // floor matches the integrated calibration to 1e-5 relative.
    EXPECT_NEAR(zeta + (at_floor - zeta) * 2, calibrated_damping_ratio(e, 2 * floor), 1e-5 * zeta);
  }
  EXPECT_THROW(discrete_restitution(0.5, floor / 2), std::invalid_argument);
  EXPECT_THROW(discrete_restitution(0.5, std::numeric_limits<double>::infinity()), std::invalid_argument);
}

TEST(Physics, TinyTimeStepsDeriveInBoundedTime) {
  // Two small disks (the calibrated pair); omega dt reaches ~1e-42.
  for (float dt : {1e-9f, 1e-20f, 1e-30f, 3e-39f}) {
    SCOPED_TRACE(dt);
    Scene s = test::empty_scene(0.5f);
    s.small = {{0.0f, 0.0f, 0.0f, 0.0f}, {0.5f, 0.0f, 0.0f, 0.0f}};
    s.dt = dt;
    const auto start = std::chrono::steady_clock::now();
    const PhysicsParams p = derive_physics(s);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    EXPECT_LT(ms, 2000.0);
    EXPECT_EQ(p.dt, dt);
    EXPECT_TRUE(std::isfinite(p.inv_dt));
    EXPECT_TRUE(std::isfinite(p.damping_offset));
    // The offset is first order in omega dt: negligible at these steps.
    EXPECT_LT(std::fabs(p.damping_offset), 1e-3f * p.two_zeta_sqrt_k);
  }
}

TEST(Physics, SceneTimeStepFloorIsNamed) {
  auto scene = [](const char* dt) {
    return std::string(R"({"domain": {"min": [0, 0], "max": [1, 1]}, "dt": )") + dt +
           R"(, "material": {"stiffness": 1e5, "restitution": 0.5},
               "small": {"radius": 0.01, "density": 1000, "particles": [[0.5, 0.5, 0, 0]]}})";
  };
  EXPECT_EQ(parse_scene(scene("1e-9"), "case.json").dt, 1e-9f);
  EXPECT_EQ(parse_scene(scene("2.94e-39"), "case.json").dt, 2.94e-39f);
  for (const char* dt : {"2.9e-39", "1.4e-45", "0", "-1e-9"}) {
    SCOPED_TRACE(dt);
    try {
      parse_scene(scene(dt), "case.json");
      ADD_FAILURE() << "dt " << dt << " was accepted";
    } catch (const SceneError& e) {
      EXPECT_EQ(e.field(), "dt");
      EXPECT_FALSE(e.value().empty());
      EXPECT_NE(std::string(e.what()).find("1 / dt must fit in a 32-bit float"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace hetsim
