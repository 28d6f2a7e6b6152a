// The fluid coupled with rigid bodies (docs/physics.md, "Coupling with rigid
// bodies"): a body's share of the kernel, buoyancy, the momentum the two
// sides exchange, the modes' bits (the device modes' too, and their
// kernels against the host's functions); and the
// soak of the fluid wave machine (scaled to fit CI).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cl/fluid_bodies.h"
#include "host/cl_fluid_pipeline.h"
#include "host/cl_runtime.h"
#include "host/errors.h"
#include "host/fixed_point.h"
#include "host/fluid_reference.h"
#include "host/physics.h"
#include "host/reference.h"
#include "host/rigid_bodies.h"
#include "tests/fluid_kernel_inputs.h"
#include "tests/test_cl_support.h"
#include "tests/test_support.h"

namespace hetsim {
namespace {

std::string scene_path(const std::string& name) { return std::string(HETSIM_SOURCE_DIR) + "/scenes/" + name; }

RigidBody box_body(float w, float h, float x, float y, float density) {
  RigidBody b;
  b.shape = BodyShape::box;
  b.vertices = {{-w / 2, -h / 2}, {w / 2, -h / 2}, {w / 2, h / 2}, {-w / 2, h / 2}};
  b.position = {x, y};
  b.density = density;
  return b;
}

// The scale of a share's gradient: |dA/dq| / h at a wall.
float slope0_scale(const float* table, float h) { return table[1] / h; }

// Along a face a polygon's share is the walls' half-plane share; inside it
// is the share at the surface; the gradient points into the solid and is
// the share's slope; a circle's share is the large particles' disk share.
TEST(FluidBodies, ABodysShareIsTheBoundarysShareAtItsSurface) {
  Scene scene = test::small_fluid_tank();
  scene.small = {{0.1f, 0.1f, 0.0f, 0.0f}};
  const FluidSetup setup = make_fluid_setup(scene, derive_physics(scene));
  const hs_fluid_params& p = setup.params;
  const float h = p.h;
  hs_body_shape square = test::unit_square();  // scaled to 10 h
  for (int k = 0; k < 4; ++k) {
    square.x[k] *= 10 * h;
    square.y[k] *= 10 * h;
  }
  square.min_x = square.min_y = -10 * h;
  square.max_x = square.max_y = 10 * h;
  const float* table = setup.wall_table.data();
  const float* disk_table = setup.disk_table.data();
  hs_float2 grad, q;
  for (float s : {0.1f, 0.4f, 0.7f}) {
    float slope;
    const float expected = hs_fluid_wall_share(s * h, table, p, &slope);
    const float share = hs_fluid_shape_share(&square, {10 * h + s * h, 2 * h}, table, disk_table, p, &grad, &q);
    EXPECT_NEAR(share, expected, 1e-5f * expected) << "q = " << s;  // the distance's rounding
    EXPECT_NEAR(grad.x, slope / h, 1e-3f * std::abs(slope / h));
    EXPECT_NEAR(grad.y, 0.0f, 1e-3f * std::abs(slope / h));
    EXPECT_LT(grad.x, 0.0f) << "the share grows towards the solid";
    EXPECT_FLOAT_EQ(q.x, 10 * h);
  }
  // Against the kernel's part inside the square by brute force (divided
  // by the lattice sum, as the tables are): exact on a face, at a corner's
  // apex; within 0.02 of the whole kernel's share (0.89 at h = 2 spacings)
  // elsewhere near a corner; the whole kernel deep inside.
  const double lattice = fluid_lattice_sum(scene.fluid->smoothing);
  auto brute = [&](double x, double y) {
    const int n = 400;
    double sum = 0.0;
    const double cell = 2.0 / n;
    for (int jy = 0; jy < n; ++jy)
      for (int ix = 0; ix < n; ++ix) {
        const double u = -1.0 + (ix + 0.5) * cell, v = -1.0 + (jy + 0.5) * cell, r = std::hypot(u, v);
        if (r < 1.0 && std::abs(x + u * h) < 10 * h && std::abs(y + v * h) < 10 * h)
          sum += 6.0 / std::numbers::pi * (1 - r) * (1 - r) * cell * cell;
      }
    return sum / lattice;
  };
  const double full = 1.0 / lattice;
  struct Point {
    float x, y;
    double tolerance;
  };
  for (const Point& pt : {Point{10.3f * h, 0.0f, 2e-3}, Point{9.6f * h, 0.0f, 2e-3}, Point{10 * h, 10 * h, 2e-3},
                          Point{10.3f * h, 10.3f * h, 0.02}, Point{9.7f * h, 9.8f * h, 0.02},
                          Point{10.5f * h, 9.7f * h, 0.02}, Point{0.0f, 0.0f, 1e-3}}) {
    const float share = hs_fluid_shape_share(&square, {pt.x, pt.y}, table, disk_table, p, &grad, &q);
    EXPECT_NEAR(share, brute(pt.x, pt.y), pt.tolerance * full) << "at (" << pt.x / h << ", " << pt.y / h << ") h";
    // The gradient against central differences of the share.
    const float e = 1e-3f * h;
    hs_float2 g2, q2;
    const float dx = (hs_fluid_shape_share(&square, {pt.x + e, pt.y}, table, disk_table, p, &g2, &q2) -
                      hs_fluid_shape_share(&square, {pt.x - e, pt.y}, table, disk_table, p, &g2, &q2)) /
                     (2 * e);
    EXPECT_NEAR(grad.x, dx, 0.02f * std::abs(slope0_scale(table, h)) + 1e-3f * std::abs(dx));
  }
  EXPECT_EQ(hs_fluid_shape_share(&square, {11.01f * h, 0.0f}, table, disk_table, p, &grad, &q), 0.0f);
  // A circle of radius 3 h: the disk share.
  hs_body_shape circle{};
  circle.radius = 3 * h;
  circle.min_x = circle.min_y = -3 * h;
  circle.max_x = circle.max_y = 3 * h;
  hs_float2 disk_grad;
  const float disk =
      hs_fluid_disk_share({3.4f * h, 0.0f}, {0.0f, 0.0f}, 3 * h, disk_table, p, &disk_grad);
  EXPECT_GT(disk, 0.0f);
  EXPECT_EQ(hs_fluid_shape_share(&circle, {3.4f * h, 0.0f}, table, disk_table, p, &grad, &q), disk);
  EXPECT_FLOAT_EQ(grad.x, disk_grad.x);
}

// Keep-outside puts a particle inside a box at wall_gap from its nearest
// face, and the body receives minus m dx / dt^2 of the push, with its torque.
TEST(FluidBodies, KeepOutsideProjectsOutOfABodyAndTheBodyTakesThePush) {
  Scene scene = test::small_fluid_tank();
  scene.small = {{0.1f, 0.1f, 0.0f, 0.0f}};
  const FluidSetup setup = make_fluid_setup(scene, derive_physics(scene));
  hs_fluid_params p = setup.params;
  const hs_body_shape square = test::unit_square();
  hs_body_params bp{};
  bp.force_scale = 1024.0f;
  bp.torque_scale = 1024.0f;
  unsigned int sums[HS_BODY_SUM_WORDS] = {};
  const hs_float2 inside{0.9f, 0.5f};
  const hs_float2 out = hs_fluid_shapes_correct({5.0f, 5.0f}, inside, 0.0f, &square, 1, setup.wall_table.data(),
                                                setup.disk_table.data(), p, bp, sums);
  EXPECT_FLOAT_EQ(out.x, 1.0f + p.wall_gap);
  EXPECT_FLOAT_EQ(out.y, 0.5f);
  const double push = double(out.x) - 0.9;
  const double force = -double(p.mass) * push * double(p.inv_dt) * double(p.inv_dt);
  EXPECT_NEAR(fixed_value(sums, bp.force_scale), force, 1e-3 * std::abs(force) + 2.0 / 1024);
  EXPECT_EQ(fixed_value(sums + 2, bp.force_scale), 0.0);
  // Pushed at (1, 0.5) along -x: torque (1, 0.5) x (F, 0) = -0.5 F.
  EXPECT_NEAR(fixed_value(sums + 4, bp.torque_scale), -0.5 * force, 1e-3 * std::abs(force) + 2.0 / 1024);
}

// A tank 0.2 m wide, liquid 0.08 m deep, and a box 0.1 m by 0.06 m of
// areal density ratio * rho0 whose bottom starts `ratio` of its height
// (at most half) under the surface; the liquid it covers is left out.
Scene floating_box_scene(float ratio) {
  Scene s = test::small_fluid_tank();
  const float d = 2.0f * s.small_radius, depth = 0.08f, w = 0.1f, h = 0.06f;
  const float y = depth - std::min(ratio, 0.5f) * h + h / 2;
  for (int j = 0; j < int(depth / d + 0.5f); ++j)
    for (int i = 0; i < 50; ++i) {
      const float px = d * (float(i) + 0.5f), py = d * (float(j) + 0.5f);
      if (std::abs(px - 0.1f) < w / 2 + s.small_radius && std::abs(py - y) < h / 2 + s.small_radius) continue;
      s.small.push_back({px, py, 0.0f, 0.0f});
    }
  s.bodies = {box_body(w, h, 0.1f, y, ratio * s.fluid->rest_density)};
  return s;
}

// The fraction of a convex polygon's area below the level y = level.
double area_fraction_below(const std::vector<std::array<float, 2>>& outline, double level) {
  auto area = [](const std::vector<std::array<double, 2>>& poly) {
    double a = 0.0;
    for (std::size_t k = 0; k < poly.size(); ++k) {
      const auto& p = poly[k];
      const auto& q = poly[(k + 1) % poly.size()];
      a += p[0] * q[1] - q[0] * p[1];
    }
    return 0.5 * std::abs(a);
  };
  std::vector<std::array<double, 2>> all, below;
  for (std::size_t k = 0; k < outline.size(); ++k) {
    const std::array<double, 2> p{outline[k][0], outline[k][1]};
    const auto& n = outline[(k + 1) % outline.size()];
    const std::array<double, 2> q{n[0], n[1]};
    all.push_back(p);
    if (p[1] <= level) below.push_back(p);
    if ((p[1] < level) != (q[1] < level)) {  // the edge crosses the level
      const double t = (level - p[1]) / (q[1] - p[1]);
      below.push_back({p[0] + t * (q[0] - p[0]), level});
    }
  }
  return below.size() < 3 ? 0.0 : area(below) / area(all);
}

struct Floating {
  double fraction = 0, area_fraction = 0, y = 0, level = 0, top_level = 0, speed = 0, angle = 0;
};

// The free surface's level in the 0.2 m tank from the liquid's area: at rest
// density each particle fills one lattice cell, (2 r)^2, so the level L
// solves 0.2 L = N (2 r)^2 + (the body's area below L).
double level_from_area(const Scene& scene, const BodyRecord& body) {
  const double d = 2.0 * scene.small_radius, liquid = double(scene.small.size()) * d * d;
  double body_area = 0.0;
  for (std::size_t k = 0; k < body.outline.size(); ++k) {
    const auto& p = body.outline[k];
    const auto& q = body.outline[(k + 1) % body.outline.size()];
    body_area += 0.5 * (double(p[0]) * q[1] - double(q[0]) * p[1]);
  }
  double lo = 0.0, hi = 0.2;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (0.2 * mid - area_fraction_below(body.outline, mid) * body_area > liquid ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}
// Runs `seconds` and averages over the last `window` s the box's submerged
// fraction (its area below the free surface's level: the top particles'
// centres away from the box, plus r, as FluidBuoyancy measures a disk's),
// the same fraction below the level the liquid's area gives
// (level_from_area), and the box's height; the largest speed and tilt over
// that window.
Floating run_floating_box(const Scene& scene, double seconds, double window) {
  Simulation sim(scene, {Mode::cpu, ""});
  const double dt = sim.physics().dt;
  const int steps = int(seconds / dt), average_from = int((seconds - window) / dt);
  Floating f;
  int samples = 0;
  for (int i = 0; i < steps; ++i) {
    sim.step();
    if (i < average_from || i % 10) continue;
    double top = -1.0;
    for (const ParticleRecord& p : sim.particles())
      if (p.x < 0.04f || p.x > 0.16f) top = std::max(top, double(p.y));
    const BodyRecord box = sim.bodies()[0];
    const double level = top + scene.small_radius;
    f.top_level += level;
    f.level += level_from_area(scene, box);
    f.y += box.centre[1];
    f.fraction += area_fraction_below(box.outline, level);
    f.area_fraction += area_fraction_below(box.outline, level_from_area(scene, box));
    f.speed = std::max(f.speed, double(std::hypot(box.velocity[0], box.velocity[1])));
    f.angle = std::max(f.angle, double(std::abs(box.angle)));
    ++samples;
  }
  f.level /= samples;
  f.top_level /= samples;
  f.y /= samples;
  f.fraction /= samples;
  f.area_fraction /= samples;
  return f;
}

TEST(FluidBodyBuoyancy, ALightBoxFloatsWithItsDensityRatioSubmerged) {
  for (float ratio : {0.5f, 0.3f}) {
    const Floating f = run_floating_box(floating_box_scene(ratio), 1.5, 0.5);
    std::printf("light box (rho_s/rho0 %.2f): centre %.5f m, level %.5f m, submerged fraction %.4f (below the "
                "level from the liquid's area, %.5f m: %.4f), speed %.4f m/s, tilt %.4f rad\n",
                ratio, f.y, f.top_level, f.fraction, f.level, f.area_fraction, f.speed, f.angle);
    RecordProperty("submerged_fraction_" + std::to_string(ratio), std::to_string(f.fraction));
    EXPECT_NEAR(f.fraction, ratio, 0.05 * ratio) << "centre " << f.y << " m, level " << f.top_level << " m";
    EXPECT_LT(f.speed, 0.05) << "at rest";
    EXPECT_LT(f.angle, 0.1) << "flat";
  }
}

// A box twice as dense as the liquid sinks under the surface and comes to
// rest on the floor (Box2D keeps its shapes 2 b2_polygonRadius = 2 cm
// apart: the box's skin and the wall edge's).
TEST(FluidBodyBuoyancy, ADenseBoxSinks) {
  const Scene scene = floating_box_scene(2.0f);
  const float start = scene.bodies[0].position[1], height = 0.06f;
  const Floating f = run_floating_box(scene, 1.0, 0.2);
  std::printf("dense box: centre %.5f m (from %.5f), bottom %.5f m above the floor, level %.5f m, speed %.4f m/s\n",
              f.y, start, f.y - height / 2, f.top_level, f.speed);
  EXPECT_LT(f.y, start - height / 2) << "it sank";
  EXPECT_LT(f.y + height / 2, f.top_level) << "under the surface";
  EXPECT_NEAR(f.y - height / 2, 0.02, 1e-3) << "on the floor, 2 cm (Box2D's skins) above its edge";
  EXPECT_LT(f.speed, 0.05) << "at rest";
}

// A square of liquid (400 particles of radius 5 mm) without walls or
// gravity, moving at 0.3 m/s onto a box that moves the other way and
// spins: the momentum of liquid plus box is kept, as the box receives
// minus what it does to the liquid.
TEST(FluidBodies, MomentumIsConservedWithABodyWithoutWalls) {
  Scene s = test::empty_scene();
  s.small_radius = 0.005f;
  s.fluid = FluidMaterial{};
  s.fluid->rest_density = 1000.0f;
  const float d = 0.01f;
  for (int j = 0; j < 20; ++j)
    for (int i = 0; i < 20; ++i) {
      const float x = -0.1f + d * (float(i) + 0.5f), y = -0.1f + d * (float(j) + 0.5f);
      if (std::abs(x - 0.02f) < 0.045f && std::abs(y - 0.01f) < 0.035f) continue;
      s.small.push_back({x, y, 0.3f, 0.0f});
    }
  s.bodies = {box_body(0.08f, 0.06f, 0.02f, 0.01f, 500.0f)};
  s.bodies[0].velocity = {-0.2f, 0.05f};
  s.bodies[0].angular_velocity = 1.0f;
  s.dt = 2e-4f;
  Simulation sim(s, {Mode::reference, ""});
  const double small_mass = fluid_particle_mass(s);
  auto momentum = [&] {
    std::array<double, 3> m{0.0, 0.0, 0.0};
    for (const ParticleRecord& p : sim.particles()) {
      m[0] += small_mass * p.vx;
      m[1] += small_mass * p.vy;
      m[2] += small_mass * std::hypot(p.vx, p.vy);
    }
    const BodyRecord b = sim.bodies()[0];
    m[0] += b.mass * b.velocity[0];
    m[1] += b.mass * b.velocity[1];
    m[2] += b.mass * std::hypot(b.velocity[0], b.velocity[1]);
    return m;
  };
  const auto before = momentum();
  const float body_vx = sim.bodies()[0].velocity[0];
  for (int i = 0; i < 300; ++i) sim.step();
  const auto after = momentum();
  EXPECT_GT(sim.bodies()[0].velocity[0], body_vx + 0.1f) << "the liquid pushed the box";
  EXPECT_NEAR(after[0], before[0], 1e-3 * before[2]);
  EXPECT_NEAR(after[1], before[1], 1e-3 * before[2]);
}

// A box, a spinning circle that falls in and a large particle in the small
// tank: every coupling of the fluid at once.
constexpr std::array<float, 2> kCircleStart{0.04f, 0.13f};
Scene box_circle_disk_scene() {
  Scene scene = floating_box_scene(0.5f);
  RigidBody circle;
  circle.shape = BodyShape::circle;
  circle.radius = 0.015f;
  circle.position = kCircleStart;
  circle.density = 1500.0f;
  circle.angular_velocity = 3.0f;
  scene.bodies.push_back(circle);
  scene.large_density = 600.0f;
  scene.large = {{0.16f, 0.12f, 0.0f, -0.3f, 0.012f}};
  scene.material.stiffness = 2e4f;
  return scene;
}

// A box, a circle and a large particle in the small tank: the cpu mode at
// 1 and 2 threads (and more) gives the reference's bits, bodies included.
TEST(FluidBodies, CpuMatchesTheReferenceBitForBitAtAnyThreadCount) {
  const Scene scene = box_circle_disk_scene();
  Simulation reference(scene, {Mode::reference, ""});
  const std::vector<ParticleRecord> expected = test::run(reference, 200);
  const std::vector<BodyRecord> expected_bodies = reference.bodies();
  for (int threads : {1, 2, 4}) {
    Simulation sim(scene, {Mode::cpu, "", threads});
    EXPECT_EQ(test::first_difference(test::run(sim, 200), expected), "") << threads << " threads";
    const std::vector<BodyRecord> bodies = sim.bodies();
    ASSERT_EQ(bodies.size(), expected_bodies.size());
    for (std::size_t b = 0; b < bodies.size(); ++b) {
      EXPECT_EQ(std::memcmp(&bodies[b].centre, &expected_bodies[b].centre, sizeof bodies[b].centre), 0)
          << "body " << b << ", " << threads << " threads";
      EXPECT_EQ(std::memcmp(&bodies[b].angle, &expected_bodies[b].angle, sizeof(float)), 0) << "body " << b;
    }
  }
}

// The cpu mode sorts the fluid in Z order (--sort incremental|full): the
// bodies' reactions are per-particle fixed-point adds and every other sum
// is in cell order, so the same bits by id as unsorted, bodies included.
TEST(FluidBodies, ZOrderSortingGivesTheUnsortedBitsById) {
  const Scene scene = box_circle_disk_scene();
  Simulation unsorted(scene, {Mode::cpu, "", 2, true, SortMode::off});
  const std::vector<ParticleRecord> expected = test::run(unsorted, 150);
  const std::vector<BodyRecord> expected_bodies = unsorted.bodies();
  ASSERT_EQ(expected_bodies.size(), 2u);
  EXPECT_GT(std::hypot(expected_bodies[1].centre[0] - kCircleStart[0],
                       expected_bodies[1].centre[1] - kCircleStart[1]),
            1e-3f)
      << "the circle moves, so its reactions count";
  for (SortMode sort : {SortMode::incremental, SortMode::full}) {
    for (int threads : {1, 2}) {
      Simulation sim(scene, {Mode::cpu, "", threads, true, sort});
      EXPECT_NE(sim.description().find("sort " + std::string(sort_mode_name(sort))), std::string::npos)
          << sim.description();
      EXPECT_EQ(test::first_difference(test::run(sim, 150), expected), "")
          << sort_mode_name(sort) << ", " << threads << " threads";
      const std::vector<BodyRecord> bodies = sim.bodies();
      ASSERT_EQ(bodies.size(), expected_bodies.size());
      for (std::size_t b = 0; b < bodies.size(); ++b) {
        EXPECT_EQ(std::memcmp(&bodies[b].centre, &expected_bodies[b].centre, sizeof bodies[b].centre), 0)
            << "body " << b << ", " << sort_mode_name(sort) << ", " << threads << " threads";
        EXPECT_EQ(std::memcmp(&bodies[b].angle, &expected_bodies[b].angle, sizeof(float)), 0)
            << "body " << b << ", " << sort_mode_name(sort);
        EXPECT_EQ(std::memcmp(&bodies[b].velocity, &expected_bodies[b].velocity, sizeof bodies[b].velocity), 0)
            << "body " << b << ", " << sort_mode_name(sort);
      }
    }
  }
}

// The sph solver has no coupling with bodies: a Scene built in code (the
// reader refuses the JSON) is refused too, with the way out.
TEST(FluidBodies, TheSphSolverRefusesBodies) {
  Scene scene = floating_box_scene(0.5f);
  scene.source = "floating_box.json";
  scene.fluid->solver = FluidSolver::sph;
  try {
    Simulation sim(scene, {Mode::cpu, ""});
    FAIL() << "sph ran a fluid with rigid bodies";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("floating_box.json"), std::string::npos) << msg;
    EXPECT_NE(msg.find("rigid bodies"), std::string::npos) << msg;
    EXPECT_NE(msg.find("\"pbf\""), std::string::npos) << msg;
  }
}

// The bodies' state in every bit: centre, angle, velocities.
std::string body_difference(const std::vector<BodyRecord>& a, const std::vector<BodyRecord>& b) {
  if (a.size() != b.size()) return std::to_string(a.size()) + " bodies against " + std::to_string(b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (std::memcmp(&a[k].centre, &b[k].centre, sizeof a[k].centre) != 0) return "body " + std::to_string(k) + " centre";
    if (std::memcmp(&a[k].angle, &b[k].angle, sizeof a[k].angle) != 0) return "body " + std::to_string(k) + " angle";
    if (std::memcmp(&a[k].velocity, &b[k].velocity, sizeof a[k].velocity) != 0)
      return "body " + std::to_string(k) + " velocity";
    if (std::memcmp(&a[k].angular_velocity, &b[k].angular_velocity, sizeof a[k].angular_velocity) != 0)
      return "body " + std::to_string(k) + " angular velocity";
  }
  return "";
}

// box_circle_disk_scene with three large particles, the circle thrown
// down into the liquid beside the box from just above its surface.
constexpr std::array<float, 2> kThrownCircleStart{0.03f, 0.097f};
Scene box_circle_disks_scene() {
  Scene scene = box_circle_disk_scene();
  scene.bodies[1].position = kThrownCircleStart;
  scene.bodies[1].velocity = {0.0f, -0.8f};
  scene.large = {{0.16f, 0.12f, 0.0f, -0.3f, 0.012f},
                 {0.185f, 0.10f, 0.0f, -0.2f, 0.01f},
                 {0.175f, 0.16f, 0.1f, 0.0f, 0.01f}};
  return scene;
}

// The device modes couple the fluid with the bodies (and the large
// particles) too: gpu, hetero (shared, copy; 1 and 2 threads) and cpu (1
// and 2 threads) give the reference's bits, particles by id and bodies.
TEST(FluidBodiesDevice, EveryModeGivesTheReferenceBitsWithBodiesAndLargeParticles) {
  const Scene scene = box_circle_disks_scene();
  const int steps = 120;
  Simulation reference(scene, {Mode::reference, ""});
  const std::vector<ParticleRecord> expected = test::run(reference, steps);
  const std::vector<BodyRecord> expected_bodies = reference.bodies();
  ASSERT_EQ(expected_bodies.size(), 2u);
  EXPECT_LT(expected_bodies[1].centre[1], kThrownCircleStart[1] - 0.005f) << "the circle goes into the liquid";
  auto check = [&](const SimulationOptions& options, const std::string& what) {
    Simulation sim(scene, options);
    EXPECT_EQ(test::first_difference(test::run(sim, steps), expected), "") << what;
    EXPECT_EQ(body_difference(sim.bodies(), expected_bodies), "") << what;
  };
  check({Mode::gpu, ""}, "gpu");
  for (int threads : {1, 2}) {
    for (bool shared : {true, false})
      check({Mode::hetero, "", threads, shared},
            "hetero " + std::string(shared ? "shared" : "copy") + ", " + std::to_string(threads) + " threads");
    check({Mode::cpu, "", threads}, "cpu, " + std::to_string(threads) + " threads");
  }
}

// Bodies and no large particles: the device's coupled passes run with an
// empty set of large particles (their buffers of one unused element).
TEST(FluidBodiesDevice, TheDeviceModesCoupleBodiesWithoutLargeParticles) {
  Scene scene = box_circle_disks_scene();
  scene.large.clear();
  const int steps = 100;
  Simulation reference(scene, {Mode::reference, ""});
  const std::vector<ParticleRecord> expected = test::run(reference, steps);
  const std::vector<BodyRecord> expected_bodies = reference.bodies();
  for (Mode mode : {Mode::gpu, Mode::hetero}) {
    Simulation sim(scene, {mode, "", 2});
    EXPECT_EQ(test::first_difference(test::run(sim, steps), expected), "") << mode_name(mode);
    EXPECT_EQ(body_difference(sim.bodies(), expected_bodies), "") << mode_name(mode);
  }
}

// The hetero mode sorted in Z order (incrementally; shared, copy) gives
// the unsorted bits by id, bodies included.
TEST(FluidBodiesDevice, HeteroZOrderSortingGivesTheUnsortedBitsById) {
  const Scene scene = box_circle_disks_scene();
  const int steps = 100;
  Simulation unsorted(scene, {Mode::hetero, "", 2, true, SortMode::off});
  const std::vector<ParticleRecord> expected = test::run(unsorted, steps);
  const std::vector<BodyRecord> expected_bodies = unsorted.bodies();
  for (bool shared : {true, false}) {
    Simulation sim(scene, {Mode::hetero, "", 2, shared, SortMode::incremental});
    EXPECT_NE(sim.description().find("sort incremental"), std::string::npos) << sim.description();
    EXPECT_EQ(test::first_difference(test::run(sim, steps), expected), "") << (shared ? "shared" : "copy");
    EXPECT_EQ(body_difference(sim.bodies(), expected_bodies), "") << (shared ? "shared" : "copy");
  }
}

// The device memory check counts the bodies' buffers (shapes, constants,
// sums): a device a byte short of the pipeline with bodies refuses the
// scene, naming it; the same fluid without bodies fits.
TEST(FluidBodiesDevice, TheMemoryCheckCountsTheBodiesBuffers) {
  Scene scene = floating_box_scene(0.5f);
  scene.source = "floating_box.json";
  const PhysicsParams physics = derive_physics(scene);
  const FluidSetup setup = make_fluid_setup(scene, physics);
  const unsigned long long with_bodies =
      fluid_pipeline_bytes(setup, scene.small.size(), 0, 16, scene.bodies.size());
  const unsigned long long alone = fluid_pipeline_bytes(setup, scene.small.size(), 0, 16);
  EXPECT_GE(with_bodies, alone + 2 * sizeof(hs_body_shape) + HS_BODY_SUM_WORDS * sizeof(cl_uint) +
                             scene.small.size() * (sizeof(hs_float2) + 8));
  DeviceInfo device = select_device("");
  device.global_memory = with_bodies - 1;
  try {
    check_fluid_device_memory(scene, physics, device);
    FAIL() << "a device a byte short was accepted";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("floating_box.json"), std::string::npos) << e.what();
  }
  device.global_memory = with_bodies;
  EXPECT_NO_THROW(check_fluid_device_memory(scene, physics, device));
  scene.bodies.clear();
  device.global_memory = alone;
  EXPECT_NO_THROW(check_fluid_device_memory(scene, physics, device));
}

// The bodies' kernels (fluid_lambda_bodies, fluid_correct_bodies,
// fluid_finish_bodies) against the host's calls of the same functions
// (cl/fluid_bodies.h) on the box, the circle and the large particles with
// particles set inside both bodies and random velocities: the same bits,
// the bodies' reaction sums included.
TEST(FluidBodiesDevice, TheBodiesKernelsMatchTheHostBitForBit) {
  Scene scene = box_circle_disks_scene();
  scene.bodies[1].position = {0.04f, 0.07f};  // in the liquid
  scene.bodies[0].velocity = {0.1f, -0.05f};
  scene.bodies[0].angular_velocity = 0.7f;
  const PhysicsParams physics = derive_physics(scene);
  RigidWorld rigid(scene, physics);
  const std::vector<hs_body_shape> shapes = rigid.shapes();
  hs_body_params bp = rigid.contact_params();
  bp.shape_count = int(shapes.size());
  const std::vector<hs_wall> walls = walls_at(scene, 0.0);
  SmallState state = initial_small_state(scene);
  const LargeState large = initial_large_state(scene);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> speed(-0.3f, 0.3f);
  for (hs_float2& v : state.velocity) v = {speed(rng), speed(rng)};
  for (std::size_t k = 0; k < 30; ++k) {  // inside the box and the circle, so that they push
    state.position[k * 7] = {0.08f + 0.0013f * float(k), 0.08f + 0.0007f * float(k)};
    state.position[k * 7 + 3] = {0.03f + 0.0006f * float(k), 0.065f + 0.0004f * float(k)};
  }
  const test::CoupledPassInputs in(scene, physics, state, large, walls);
  const FluidSetup& setup = in.setup;
  const hs_fluid_params& p = in.p;
  const CellGrid& cells = in.cells;
  const hs_fluid_disks& disks = in.disks;
  const std::vector<hs_float2>& start = in.start;
  const std::size_t n = state.position.size(), body_count = scene.bodies.size();

  const int shape_count = int(shapes.size());
  const float* table = setup.wall_table.data();
  std::vector<float> lambda(n), density(n), cap(n);
  std::vector<hs_float2> corrected(n), moved(n), velocity(n);
  std::vector<int> pushed(n);
  std::vector<unsigned int> correct_sums(HS_BODY_SUM_WORDS * body_count, 0u), drag_sums = correct_sums;
  for (std::size_t i = 0; i < n; ++i)
    lambda[i] = hs_fluid_lambda_bodies(int(i), state.position.data(), cells.cell_of.data(), cells.cell_start.data(),
                                       cells.cell_count.data(), cells.cell_particles.data(), walls.data(), table,
                                       disks, shapes.data(), shape_count, p, &density[i]);
  for (std::size_t i = 0; i < n; ++i) {
    hs_fluid_coupled_record record;
    corrected[i] = hs_fluid_correct_bodies(int(i), state.position.data(), start[i], lambda.data(),
                                           cells.cell_of.data(), cells.cell_start.data(), cells.cell_count.data(),
                                           cells.cell_particles.data(), walls.data(), table, disks, shapes.data(),
                                           shape_count, p, bp, correct_sums.data(), &record);
    cap[i] = record.cap;
    moved[i] = record.moved;
    pushed[i] = record.disk_pushed;
    hs_float2 v = hs_fluid_xsph(int(i), state.position.data(), state.velocity.data(), cells.cell_of.data(),
                                cells.cell_start.data(), cells.cell_count.data(), cells.cell_particles.data(),
                                walls.data(), table, p);
    v += hs_fluid_disks_drag(state.position[i], state.velocity[i], cells.cell_of[i], disks, p) +
         hs_fluid_shapes_drag(state.position[i], state.velocity[i], shapes.data(), shape_count, table,
                              disks.table, p, bp, drag_sums.data());
    velocity[i] = v;
  }
  std::size_t differ = 0;
  for (std::size_t i = 0; i < n; ++i) differ += corrected[i].x != moved[i].x || corrected[i].y != moved[i].y;
  EXPECT_GT(differ, 40u) << "the bodies push";
  const std::vector<unsigned int> zero(correct_sums.size(), 0u);
  for (std::size_t b = 0; b < body_count; ++b) {
    EXPECT_NE(fixed_value(&correct_sums[HS_BODY_SUM_WORDS * b + 2], bp.force_scale), 0.0) << "body " << b;
    EXPECT_NE(fixed_value(&drag_sums[HS_BODY_SUM_WORDS * b], bp.force_scale), 0.0) << "body " << b;
  }

  const DeviceInfo device = select_device("");
  cl::Context context(device.device);
  cl::CommandQueue queue(context, device.device);
  cl::Program program = build_program(context, device, "fluid_pipeline.cl");
  using test::input_buffer;
  const test::CoupledPassBuffers b(context, scene, in, state, large, walls);
  const cl::Buffer lambda_in = input_buffer(context, lambda), shapes_in = input_buffer(context, shapes),
                   body_params = input_buffer(context, std::vector<hs_body_params>{bp});
  const std::size_t vec = n * sizeof(hs_float2), word = n * sizeof(float), sums = zero.size() * sizeof(cl_uint);
  cl::Buffer lambda_out(context, CL_MEM_READ_WRITE, word), density_out(context, CL_MEM_READ_WRITE, word),
      corrected_out(context, CL_MEM_READ_WRITE, vec), cap_out(context, CL_MEM_READ_WRITE, word),
      moved_out(context, CL_MEM_READ_WRITE, vec), pushed_out(context, CL_MEM_READ_WRITE, word),
      position_out(context, CL_MEM_READ_WRITE, vec), velocity_out(context, CL_MEM_READ_WRITE, vec),
      correct_sums_out(context, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, sums, const_cast<unsigned*>(zero.data())),
      drag_sums_out(context, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, sums, const_cast<unsigned*>(zero.data()));
  const cl::NDRange global((n + 63) / 64 * 64), local(64);
  // Each kernel reads the host's inputs: each is checked on its own.
  cl::Kernel lambda_kernel(program, "fluid_lambda_bodies");
  test::set_args(lambda_kernel, b.position, b.cell_of, b.cell_start, b.cell_count, b.cell_particles, b.walls,
                 b.table, b.centre, b.radius, b.large_velocity, b.large_start, b.large_count, b.large_index,
                 b.disk_table, shapes_in, body_params, b.params, lambda_out, density_out);
  queue.enqueueNDRangeKernel(lambda_kernel, cl::NullRange, global, local);
  cl::Kernel correct(program, "fluid_correct_bodies");
  test::set_args(correct, b.position, b.start, lambda_in, b.cell_of, b.cell_start, b.cell_count, b.cell_particles,
                 b.walls, b.table, b.centre, b.radius, b.large_velocity, b.large_start, b.large_count, b.large_index,
                 b.disk_table, shapes_in, body_params, correct_sums_out, b.params, corrected_out, cap_out, moved_out,
                 pushed_out);
  queue.enqueueNDRangeKernel(correct, cl::NullRange, global, local);
  cl::Kernel finish(program, "fluid_finish_bodies");
  test::set_args(finish, b.position, b.velocity, b.start, b.ids, b.cell_of, b.cell_start, b.cell_count,
                 b.cell_particles, b.walls, b.table, b.centre, b.radius, b.large_velocity, b.large_start,
                 b.large_count, b.large_index, b.disk_table, shapes_in, body_params, drag_sums_out, b.params,
                 b.small_params, position_out, velocity_out, b.status, b.outside);
  queue.enqueueNDRangeKernel(finish, cl::NullRange, global, local);
  using test::read_back;
  using test::same_bits;
  EXPECT_TRUE(same_bits(read_back<float>(queue, lambda_out, n), lambda));
  EXPECT_TRUE(same_bits(read_back<float>(queue, density_out, n), density));
  EXPECT_TRUE(same_bits(read_back<hs_float2>(queue, corrected_out, n), corrected));
  EXPECT_TRUE(same_bits(read_back<float>(queue, cap_out, n), cap));
  EXPECT_TRUE(same_bits(read_back<hs_float2>(queue, moved_out, n), moved));
  EXPECT_TRUE(same_bits(read_back<int>(queue, pushed_out, n), pushed));
  EXPECT_TRUE(same_bits(read_back<unsigned int>(queue, correct_sums_out, zero.size()), correct_sums));
  EXPECT_TRUE(same_bits(read_back<unsigned int>(queue, drag_sums_out, zero.size()), drag_sums));
  EXPECT_TRUE(same_bits(read_back<hs_float2>(queue, position_out, n), state.position));
  EXPECT_TRUE(same_bits(read_back<hs_float2>(queue, velocity_out, n), velocity));
}

// The fluid wave machine's step rule (docs/scenes.md, the scene): dt = 0.2
// spacings at 10 m/s, so that a particle may move at 25 m/s (its radius a
// step): the jets that the waves throw up the end walls outrun the bores.
double wave_machine_dt(double spacing) { return 0.2 * spacing / 10.0; }

// scenes/wavemachine_fluid.json scaled for CI: the same tank, motion,
// material and bodies, the same depth of liquid at `spacing` (50,000
// particles at the scene's 7 mm, scaled by the area), `large` large
// particles of radius 0.04..0.06 m (the scene's 0.015..0.03 m would be
// smaller than the coarse fluid's particles), and the scene's dt rule.
Scene scaled_wave_machine(double spacing, int large) {
  std::ifstream in(scene_path("wavemachine_fluid.json"));
  nlohmann::json j = nlohmann::json::parse(in);
  const double scene_spacing = j["small"]["fills"][0]["spacing"];
  EXPECT_EQ(float(double(j["dt"])), float(wave_machine_dt(scene_spacing))) << "the scene follows its dt rule";
  const double count = double(j["small"]["fills"][0]["count"]) * (scene_spacing / spacing) * (scene_spacing / spacing);
  j["small"]["radius"] = spacing / 2;
  j["small"]["fills"][0]["spacing"] = spacing;
  j["small"]["fills"][0]["count"] = std::llround(count);
  j["large"]["fills"][0]["count"] = large;
  j["large"]["fills"][0]["radius"] = {0.04, 0.06};
  j["dt"] = wave_machine_dt(spacing);
  return parse_scene(j.dump(), "wavemachine_fluid.json (scaled)");
}

// "No blow-up and no particle outside the tank over 100,000 steps of the
// fluid wave machine", on a scaled copy (docs/scenes.md): every 1,000
// steps, every particle and body centre is on the inner side of each of
// the tank's four walls where they are now, and the liquid's mean density
// (walls' share included) stays within bounds; a blow-up (non-finite or
// too fast) throws from step().
TEST(FluidSoak, TheFluidWaveMachineHoldsFor100000Steps) {
  const Scene scene = scaled_wave_machine(0.05, 12);
  Simulation sim(scene, {Mode::cpu, ""});
  PbfSolver densities(scene, sim.physics());
  const int steps = 100000, every = 1000;
  double lowest = 1e9, highest = 0.0;
  while (sim.steps_taken() < steps) {
    for (int s = 0; s < every; ++s) ASSERT_NO_THROW(sim.step()) << "step " << sim.steps_taken();
    if (sim.steps_taken() % 10000 == 0) std::fprintf(stderr, "soak: %lld steps\n", sim.steps_taken());
    const std::vector<hs_wall> walls = sim.walls_now();
    ASSERT_EQ(walls.size(), 4u);
    const hs_float2 centre{0.0f, 0.0f};  // the pivot, the tank's centre
    auto inside = [&](float x, float y) {
      for (const hs_wall& w : walls) {
        auto side = [&](hs_float2 p) { return (w.bx - w.ax) * (p.y - w.ay) - (w.by - w.ay) * (p.x - w.ax); };
        if (!(side({x, y}) * side(centre) > 0.0f)) return false;
      }
      return true;
    };
    SmallState small;
    for (const ParticleRecord& p : sim.particles()) {
      ASSERT_TRUE(inside(p.x, p.y)) << (p.group == Group::small ? "fluid" : "large") << " particle " << p.id
                                    << " at (" << p.x << ", " << p.y << ") left the tank by " << sim.steps_taken()
                                    << " steps";
      if (p.group != Group::small) continue;
      small.position.push_back({p.x, p.y});
      small.velocity.push_back({p.vx, p.vy});
      small.id.push_back(p.id);
    }
    for (const BodyRecord& b : sim.bodies())
      ASSERT_TRUE(inside(b.centre[0], b.centre[1])) << "a body left the tank by " << sim.steps_taken() << " steps";
    std::vector<float> density;
    densities.relative_density(small, walls, density);
    double sum = 0.0;
    for (float d : density) sum += d;
    const double mean = sum / double(density.size());
    lowest = std::min(lowest, mean);
    highest = std::max(highest, mean);
    ASSERT_GT(mean, 0.8) << "mean rho / rho0 after " << sim.steps_taken() << " steps";
    ASSERT_LT(mean, 1.05) << "mean rho / rho0 after " << sim.steps_taken() << " steps";
  }
  std::printf("soak: %d steps of %.3g s (%.1f s simulated), mean rho / rho0 in [%.4f, %.4f]\n", steps,
              double(sim.physics().dt), steps * double(sim.physics().dt), lowest, highest);
  RecordProperty("mean_density_range", std::to_string(lowest) + ".." + std::to_string(highest));
}

}  // namespace
}  // namespace hetsim
