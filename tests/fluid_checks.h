// The fluid's validation measurements, shared by the pbf and sph tests
// (tests/test_fluid.cpp, tests/test_fluid_sph.cpp): a column settling in
// its tank, the dam break's front against Martin & Moyce, and a step from
// shuffled slots.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <random>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <numeric>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "host/fluid_reference.h"
#include "host/physics.h"
#include "tests/test_support.h"

namespace hetsim::test {

// (T, Z) points of a CSV file whose comment lines start with '#'.
inline std::vector<std::pair<double, double>> read_points(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::pair<double, double>> points;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 'T') continue;
    std::istringstream row(line);
    double t = 0, z = 0;
    char comma = 0;
    if (row >> t >> comma >> z) points.push_back({t, z});
  }
  return points;
}

struct Column {
  double mean_density = 0.0;  // of rho_i / rho0 below the top h
  int inside = 0;             // the particles averaged
  double bottom_force = 0.0;  // the walls' push, y, averaged over the last 0.1 s, N/m
  double weight = 0.0;        // rho0 g H W, H the measured surface height
  double height = 0.0;
  float fastest = 0.0f;
  bool failed = false;        // a step reported a failure
};

// Runs `solver` (PbfSolver or SphSolver) for 0.4 s on the column of `scene`
// (a tank 0.1 m wide, its bottom at y = 0, g = 9.81) serially.
template <class Solver>
Column settle_column(const Scene& scene, const PhysicsParams& physics, Solver& solver) {
  SmallState state = initial_small_state(scene), next;
  const std::vector<hs_wall> walls = walls_at(scene, 0.0);
  const FluidDispatch serial = serial_fluid_dispatch();
  CellGrid cells;
  StepProfile profile;
  const int steps = int(0.4 / physics.dt), averaged = int(0.1 / physics.dt);
  Column c;
  for (int s = 0; s < steps && !c.failed; ++s) {
    c.failed = solver.step(state, walls, serial, next, cells, profile) != HS_NO_FAILURE;
    std::swap(state, next);
    if (s >= steps - averaged) c.bottom_force += solver.last_wall_force().y;
  }
  c.bottom_force /= averaged;
  float top = -1e9f;
  for (std::size_t i = 0; i < state.position.size(); ++i) {
    top = std::max(top, state.position[i].y);
    c.fastest = std::max(c.fastest, std::hypot(state.velocity[i].x, state.velocity[i].y));
  }
  c.height = top + scene.small_radius;
  c.weight = double(scene.fluid->rest_density) * 9.81 * c.height * 0.1;
  std::vector<float> density;
  solver.relative_density(state, walls, density);
  double sum = 0.0;
  for (std::size_t i = 0; i < density.size(); ++i) {
    if (state.position[i].y > top - solver.params().h) continue;  // the free surface lacks neighbours
    sum += density[i];
    ++c.inside;
  }
  c.mean_density = sum / c.inside;
  return c;
}

// The column's figures against their limits: rest density within 1 %, the
// weight on the bottom within 5 %, nothing faster than 0.05 m/s.
inline void expect_column_at_rest(const Column& c) {
  EXPECT_FALSE(c.failed);
  EXPECT_LE(std::abs(c.mean_density - 1.0), 0.01)
      << "mean rho / rho0 = " << c.mean_density << " over " << c.inside << " particles";
  EXPECT_LE(std::abs(c.bottom_force / c.weight - 1.0), 0.05)
      << "the bottom carries " << c.bottom_force << " N/m; rho0 g H W = " << c.weight << " (H = " << c.height << " m)";
  EXPECT_LT(c.fastest, 0.05f) << "a column at rest";
}

// Gives the particles of `scene` random velocities (0.1 m/s to the right
// on average, +-0.2 m/s each way), runs 300 steps in the reference mode, and
// returns the momentum per unit mass (sum of vx, sum of vy) and sum |v|,
// before and after.
struct Momentum {
  std::array<double, 3> before, after;
};
inline Momentum run_with_random_velocities(Scene scene, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> speed(-0.2f, 0.2f);
  for (SmallParticle& p : scene.small) {
    p.vx = 0.1f + speed(rng);
    p.vy = speed(rng);
  }
  Simulation sim(scene, {Mode::reference, ""});
  auto momentum = [&] {
    std::array<double, 3> m{0.0, 0.0, 0.0};
    for (const ParticleRecord& p : sim.particles()) {
      m[0] += p.vx;
      m[1] += p.vy;
      m[2] += std::hypot(p.vx, p.vy);
    }
    return m;
  };
  Momentum m;
  m.before = momentum();
  for (int i = 0; i < 300; ++i) sim.step();
  m.after = momentum();
  return m;
}

struct FrontPoint {
  double T, measured, simulated;  // Z = x/a at T = t sqrt(2g/a)
};
// The dam break's front (max x + r, a = 0.1 m) in the cpu mode at Martin &
// Moyce's T <= 2.5 (tests/data/martin_moyce_1952.csv).
inline std::vector<FrontPoint> dam_break_front(const Scene& scene) {
  const auto data = read_points(std::string(HETSIM_SOURCE_DIR) + "/tests/data/martin_moyce_1952.csv");
  Simulation sim(scene, {Mode::cpu, ""});
  const double a = 0.1, g = 9.81, time_scale = std::sqrt(2.0 * g / a);
  std::vector<FrontPoint> front;
  for (const auto& [T, Z] : data) {
    if (T > 2.5) continue;
    while (sim.time() * time_scale < T) sim.step();
    float x = 0.0f;
    for (const ParticleRecord& p : sim.particles()) x = std::max(x, p.x + p.radius);
    front.push_back({T, Z, x / a});
  }
  return front;
}

// `state` in shuffled slots: slot k holds slot order[k] of `state`.
inline SmallState shuffled_state(const SmallState& state, unsigned seed, std::vector<std::uint32_t>& order) {
  order.resize(state.position.size());
  std::iota(order.begin(), order.end(), 0u);
  std::shuffle(order.begin(), order.end(), std::mt19937(seed));
  SmallState shuffled;
  for (std::uint32_t k : order) {
    shuffled.position.push_back(state.position[k]);
    shuffled.velocity.push_back(state.velocity[k]);
    shuffled.id.push_back(state.id[k]);
  }
  return shuffled;
}

// A step from shuffled slots (shuffled_state's `order`) gave `expected`'s
// bits, particle by particle.
inline void expect_same_bits_by_order(const SmallState& shuffled, const SmallState& expected,
                                      const std::vector<std::uint32_t>& order) {
  for (std::size_t k = 0; k < order.size(); ++k) {
    const std::size_t i = order[k];
    ASSERT_EQ(shuffled.id[k], expected.id[i]);
    ASSERT_EQ(std::memcmp(&shuffled.position[k], &expected.position[i], sizeof(hs_float2)), 0)
        << "id " << expected.id[i];
    ASSERT_EQ(std::memcmp(&shuffled.velocity[k], &expected.velocity[i], sizeof(hs_float2)), 0)
        << "id " << expected.id[i];
  }
}

// The cpu mode sorted (incrementally, fully; 1 and 2 threads) against the
// unsorted reference, by id, over `steps`.
inline void expect_cpu_sorting_matches(const Scene& scene, int steps) {
  Simulation reference(scene, {Mode::reference, ""});
  const std::vector<ParticleRecord> expected = run(reference, steps);
  for (SortMode sort : {SortMode::incremental, SortMode::full}) {
    for (int threads : {1, 2}) {
      Simulation sim(scene, {Mode::cpu, "", threads, true, sort});
      EXPECT_EQ(first_difference(run(sim, steps), expected), "")
          << sim.description() << ": " << scene.large.size() << " large, " << threads << " threads";
      EXPECT_NE(sim.description().find("sort " + std::string(sort_mode_name(sort))), std::string::npos)
          << sim.description();
    }
  }
}

}  // namespace hetsim::test
