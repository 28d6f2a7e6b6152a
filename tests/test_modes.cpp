// Every execution and memory mode against the reference, bit for bit;
// determinism across thread counts and runs; the large-small merge under
// contention; the large-particle broadphase.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <algorithm>
#include <numeric>
#include <random>
#include <set>
#include <thread>

#include "cl/neighbours.h"
#include "scheduler/control_thread.h"
#include "scheduler/lane_contacts.h"
#include "scheduler/large_broadphase.h"
#include "scheduler/large_parallel.h"
#include "host/reference.h"
#include "scheduler/small_parallel.h"
#include "scheduler/step_common.h"
#include "tests/test_support.h"
#include "scheduler/zorder_sort.h"

namespace hetsim {
namespace {

struct ModeCase {
  Mode mode;
  bool shared_memory;
  int threads;
};

std::string mode_case_name(const ModeCase& c) {
  return std::string(mode_name(c.mode)) + (c.mode == Mode::hetero ? (c.shared_memory ? "_shared" : "_copy") : "") +
         "_threads" + std::to_string(c.threads);
}

const ModeCase kModeCases[] = {
    {Mode::hetero, true, 0}, {Mode::hetero, false, 0}, {Mode::hetero, true, 1},
    {Mode::gpu, true, 0},    {Mode::cpu, true, 0},     {Mode::cpu, true, 1},
};

class EveryMode : public ::testing::TestWithParam<ModeCase> {};

TEST_P(EveryMode, MatchesTheReferenceBitForBitOnRandomScenes) {
  const ModeCase c = GetParam();
  for (std::uint32_t seed : {21u, 22u, 23u}) {
    const Scene scene = test::random_scene(seed, 2500, 40 * int(seed - 20), true, 0.3f);
    Simulation sim(scene, {c.mode, "", c.threads, c.shared_memory});
    Simulation reference(scene, {Mode::reference, ""});
    for (int chunk = 0; chunk < 4; ++chunk) {
      const auto a = test::run(sim, 50);
      const auto b = test::run(reference, 50);
      ASSERT_EQ(test::first_difference(a, b), "") << "seed " << seed << ", after " << (chunk + 1) * 50 << " steps";
    }
  }
}

TEST_P(EveryMode, MatchesTheReferenceOnTheWavemachine) {
  const ModeCase c = GetParam();
  const Scene scene = load_scene(std::string(HETSIM_SOURCE_DIR) + "/scenes/wavemachine.json");
  Simulation sim(scene, {c.mode, "", c.threads, c.shared_memory});
  Simulation reference(scene, {Mode::reference, ""});
  ASSERT_EQ(test::first_difference(test::run(sim, 60), test::run(reference, 60)), "");
}

INSTANTIATE_TEST_SUITE_P(Modes, EveryMode, ::testing::ValuesIn(kModeCases),
                         [](const auto& test_info) { return mode_case_name(test_info.param); });

// Neighbour lists (scene small.neighbour_skin) in every mode, sorted or
// not: the reference's bits at every skin, from lists rebuilt every few
// steps to lists that last. The reference has no lists.
TEST(NeighbourLists, EveryModeMatchesTheReferenceAtEverySkin) {
  constexpr int kSteps = 160;
  for (std::uint32_t seed : {41u, 42u}) {
    Scene scene = test::random_scene(seed, 2500, 60, true, 0.3f);
    Simulation reference(scene, {Mode::reference, ""});
    const auto expected = test::run(reference, kSteps);
    EXPECT_EQ(reference.neighbour_list_builds(), 0);
    long long builds_at_last_skin = kSteps + 1;
    for (float skin : {0.005f, 0.1f, 2.0f}) {
      scene.neighbour_skin = skin;
      long long builds_at_one_skin = -1;
      for (const ModeCase& c : kModeCases) {
        for (SortMode sort : {SortMode::off, SortMode::incremental, SortMode::full}) {
          if (sort != SortMode::off && c.mode == Mode::gpu) continue;  // the gpu mode does not sort
          Simulation sim(scene, {c.mode, "", c.threads, c.shared_memory, sort});
          ASSERT_EQ(test::first_difference(test::run(sim, kSteps), expected), "")
              << mode_case_name(c) << ", sort " << sort_mode_name(sort) << ", seed " << seed << ", skin " << skin;
          const long long builds = sim.neighbour_list_builds();
          EXPECT_GE(builds, 1);
          // The pool lists the large particles' candidates too (not the gpu
          // mode, whose large particles are on the device).
          if (c.mode == Mode::gpu) EXPECT_EQ(sim.large_list_builds(), 0);
          else EXPECT_GE(sim.large_list_builds(), 1) << mode_case_name(c) << ", skin " << skin;
          // The rebuilds depend only on the motion: the same in every mode.
          if (sort == SortMode::off) {
            if (builds_at_one_skin < 0) builds_at_one_skin = builds;
            EXPECT_EQ(builds, builds_at_one_skin) << mode_case_name(c) << ", skin " << skin;
          }
        }
      }
      // A wider skin lasts longer; the thinnest is rebuilt every few steps.
      if (skin < 1.0f) {
        EXPECT_LT(builds_at_one_skin, builds_at_last_skin) << "skin " << skin;
      }
      EXPECT_LE(builds_at_one_skin, builds_at_last_skin) << "skin " << skin;
      if (skin < 0.01f) {
        EXPECT_GE(builds_at_one_skin, 20);
      }
      builds_at_last_skin = builds_at_one_skin;
      std::printf("seed %u, skin %.3f r: %lld builds in %d steps\n", seed, double(skin), builds_at_one_skin, kSteps);
    }
  }
}

// A calm, touching bed whose Z order holds for stretches of steps while
// the lists last, and then changes when a few disks drift across a cell
// edge: the new order must retire the lists at once (they hold slots),
// whether applied in the step that finds it (cpu) or in the next (hetero).
TEST(NeighbourLists, ANewOrderRetiresTheListsAtOnce) {
  Scene scene = test::empty_scene(0.5f, 0.3f);
  const float r = scene.small_radius;
  for (int row = 0; row < 30; ++row)
    for (int col = 0; col < 30; ++col)  // spacing just under a diameter: every disk touches its neighbours
      scene.small.push_back({-0.5f + (float(col) + 0.5f * float(row % 2)) * 1.98f * r,
                             -0.5f + float(row) * 1.72f * r, 0.0f, 0.0f});
  for (int k = 0; k < 8; ++k)  // slow drifters across the bed's cells
    scene.small.push_back({-0.4f + float(k) * 0.09f, 0.2f, 0.02f, -0.01f});
  scene.neighbour_skin = 2.0f;
  constexpr int kSteps = 400;
  Simulation reference(scene, {Mode::reference, ""});
  const auto expected = test::run(reference, kSteps);
  for (Mode mode : {Mode::cpu, Mode::hetero}) {
    for (SortMode sort : {SortMode::incremental, SortMode::full}) {
      Simulation sim(scene, {mode, "", 2, true, sort});
      const std::string what = std::string(mode_name(mode)) + ", sort " + sort_mode_name(sort);
      EXPECT_EQ(test::first_difference(test::run(sim, kSteps), expected), "") << what;
      EXPECT_LT(sim.neighbour_list_builds(), kSteps) << what << ": some steps keep the order and the lists";
    }
  }
}

// A resting bed, with large disks running into it and into each other
// faster than the small ones move: the pool's lists are rebuilt for the
// large particles' motion alone (a list that missed a small or a large
// neighbour would change the bits), the small lists seldom.
TEST(NeighbourLists, LargeParticlesInMotionRebuildThePoolsLists) {
  Scene scene = test::empty_scene(0.5f, 0.3f);
  const float r = scene.small_radius;
  for (int row = 0; row < 12; ++row)
    for (int col = 0; col < 60; ++col)  // spacing just over a diameter: at rest, not touching
      scene.small.push_back({-0.6f + (float(col) + 0.5f * float(row % 2)) * 2.02f * r, -0.5f + float(row) * 1.76f * r,
                             0.0f, 0.0f});
  // The bed's top is at y = -0.296; the disks meet it, or each other, about
  // two thirds of the way through the run.
  scene.large.push_back({-0.3f, -0.2f, 0.0f, -1.5f, 0.05f});   // down into the bed
  scene.large.push_back({0.34f, -0.265f, -2.0f, 0.0f, 0.03f});  // along its top, into the next one
  scene.large.push_back({0.2f, -0.255f, 0.0f, 0.0f, 0.04f});
  scene.neighbour_skin = 0.4f;
  constexpr int kSteps = 600;
  Simulation reference(scene, {Mode::reference, ""});
  const auto expected = test::run(reference, kSteps);
  for (Mode mode : {Mode::cpu, Mode::hetero}) {
    for (int threads : {1, 2}) {
      Simulation sim(scene, {mode, "", threads, true});
      const std::string what = std::string(mode_name(mode)) + ", " + std::to_string(threads) + " threads";
      EXPECT_EQ(test::first_difference(test::run(sim, kSteps), expected), "") << what;
      // 50 builds were measured: the lists last several steps each.
      EXPECT_GE(sim.large_list_builds(), sim.neighbour_list_builds() + 20) << what;
      EXPECT_LE(sim.large_list_builds(), 100) << what;
      std::printf("%s: %lld small, %lld large list builds, in %g s\n", what.c_str(), sim.neighbour_list_builds(),
                  sim.large_list_builds(), sim.time());
    }
  }
}

// Large particles alone: the pool's lists follow their drift in both modes
// alike (the hetero step's device has no small lists to rebuild).
TEST(NeighbourLists, LargeParticlesAloneRebuildOnlyForTheirDrift) {
  Scene scene = test::random_scene(45, 0, 40, true, 0.3f);
  ASSERT_TRUE(scene.small.empty());
  scene.neighbour_skin = 0.4f;
  constexpr int kSteps = 300;
  Simulation reference(scene, {Mode::reference, ""}), cpu(scene, {Mode::cpu, ""}), hetero(scene, {Mode::hetero, ""});
  const auto expected = test::run(reference, kSteps);
  EXPECT_EQ(test::first_difference(test::run(cpu, kSteps), expected), "");
  EXPECT_EQ(test::first_difference(test::run(hetero, kSteps), expected), "");
  EXPECT_GE(cpu.large_list_builds(), 2);
  EXPECT_LT(cpu.large_list_builds(), kSteps / 3);
  EXPECT_EQ(hetero.large_list_builds(), cpu.large_list_builds());
}

// Large disks pressing into a bed, with the scene silent on the skin: the
// cpu mode searches the grid for the small disks' contacts and lists the
// large disks' candidates. Where those lists serve a step, the large-small
// contacts run beside the grid build, before this step's grid exists
// (LargeParallel::small_part_reads_grid). The reference's bits, on one
// thread and two.
TEST(PoolLists, LargeSmallBesideTheGridBuildKeepsTheReferenceBits) {
  Scene scene = test::empty_scene(0.5f, 0.3f);
  test::add_box(scene, -0.9f, -0.9f, 0.9f, 0.9f);
  const float r = scene.small_radius;
  const float floor = -0.9f;
  // A bed at rest on the floor, its ids in no order along a row: a large
  // disk's contacts summed in another order than the grid's (cell, then
  // id) change the bits.
  for (int row = 0; row < 10; ++row)
    for (int col = 0; col < 80; ++col)  // spacing just over a diameter: at rest, not touching
      scene.small.push_back({-0.8f + (float(col) + 0.5f * float(row % 2)) * 2.02f * r,
                             floor + r + float(row) * 1.76f * r, 0.0f, 0.0f});
  std::mt19937 rng(13);
  std::shuffle(scene.small.begin(), scene.small.end(), rng);
  const float top = floor + r + 9.0f * 1.76f * r + r;
  const float speed = 0.3f;
  for (int k = 0; k < 12; ++k) {  // just touching its top, moving down into it
    const float radius = 0.02f + 0.002f * float(k % 5);
    scene.large.push_back({-0.75f + float(k) * 0.13f, top + radius - 0.02f * r, 0.0f, -speed, radius});
  }
  constexpr int kSteps = 300;
  Simulation reference(scene, {Mode::reference, ""});
  const auto expected = test::run(reference, kSteps);
  for (int threads : {1, 2}) {
    Simulation sim(scene, {Mode::cpu, "", threads});
    const std::string what = std::to_string(threads) + " threads";
    ASSERT_EQ(test::first_difference(test::run(sim, kSteps), expected), "") << what;
    EXPECT_EQ(sim.neighbour_list_builds(), 0) << what;  // the grid path for the small disks
    EXPECT_GE(sim.large_list_builds(), 1) << what;
    EXPECT_LT(sim.large_list_builds(), kSteps / 4) << what << ": the lists serve most steps";
  }
  // The bed slowed every large disk: their contacts were there to sum.
  for (const auto& disk : reference.scene_now().large)
    EXPECT_GT(disk.vy, -0.8f * speed) << "the large disk at x = " << disk.x << " met no bed";
}

// Without small.neighbour_skin the device modes list their neighbours and
// the cpu mode searches the grid every step (what measured fastest in each);
// the pool lists the large particles' candidates in the cpu and hetero
// modes either way.
TEST(NeighbourLists, EachModeChoosesWhereTheSceneIsSilent) {
  const Scene scene = test::random_scene(43, 1500, 20, true, 0.3f);
  ASSERT_FALSE(scene.neighbour_skin.has_value());
  Simulation cpu(scene, {Mode::cpu, ""}), hetero(scene, {Mode::hetero, ""}), gpu(scene, {Mode::gpu, ""});
  test::run(cpu, 40);
  test::run(hetero, 40);
  test::run(gpu, 40);
  EXPECT_EQ(cpu.neighbour_list_builds(), 0);
  EXPECT_GE(hetero.neighbour_list_builds(), 1);
  EXPECT_GE(gpu.neighbour_list_builds(), 1);
  EXPECT_GE(cpu.large_list_builds(), 1);
  EXPECT_GE(hetero.large_list_builds(), 1);
  EXPECT_EQ(gpu.large_list_builds(), 0);
  // A skin of 0 turns every list off.
  Scene unlisted = scene;
  unlisted.neighbour_skin = 0.0f;
  for (Mode mode : {Mode::cpu, Mode::hetero, Mode::gpu}) {
    Simulation sim(unlisted, {mode, ""});
    test::run(sim, 40);
    EXPECT_EQ(sim.neighbour_list_builds() + sim.large_list_builds(), 0) << mode_name(mode);
  }
}

// FNV-1a over the bytes of every particle record.
std::uint64_t state_hash(const std::vector<ParticleRecord>& particles) {
  std::uint64_t h = 1469598103934665603ull;
  for (const ParticleRecord& p : particles) {
    const float values[5] = {p.x, p.y, p.vx, p.vy, p.radius};
    const auto* bytes = reinterpret_cast<const unsigned char*>(values);
    for (std::size_t b = 0; b < sizeof values; ++b) h = (h ^ bytes[b]) * 1099511628211ull;
  }
  return h;
}

TEST(Determinism, SameHashAcrossThreadCountsRunsAndModes) {
  const Scene scene = test::random_scene(31, 3000, 150, true, 0.2f);
  Simulation reference(scene, {Mode::reference, ""});
  const std::uint64_t expected = state_hash(test::run(reference, 150));
  for (Mode mode : {Mode::cpu, Mode::hetero}) {
    for (int threads : {1, 2, 3, 4, 8}) {
      for (int run = 0; run < 2; ++run) {
        Simulation sim(scene, {mode, "", threads, true});
        EXPECT_EQ(state_hash(test::run(sim, 150)), expected)
            << mode_name(mode) << " with " << threads << " threads, run " << run;
      }
    }
  }
}

// Many large particles pressed onto the same small ones: each small particle
// receives reactions from several groups, which the merge must sum in
// ascending large index.
TEST(Merge, ManyLargeParticlesOnTheSameSmallOnesMatchTheReference) {
  Scene s = test::empty_scene(0.3f, 0.1f);
  // The viscous law: these overlaps are far deeper than any contact table is
  // sized for (the spring law refuses them, HS_STEP_CONTACTS_FULL); the merge
  // is what this test is about.
  s.material.tangential = TangentialLaw::viscous;
  s.small_radius = 0.01f;
  for (int i = 0; i < 400; ++i)
    s.small.push_back({-0.1f + 0.02f * float(i % 20), -0.1f + 0.02f * float(i / 20), 0.0f, 0.0f});
  std::mt19937 rng(5);
  auto uniform = [&](float lo, float hi) { return lo + (hi - lo) * float(rng() >> 8) * (1.0f / 16777216.0f); };
  // 200 large disks of radius 0.012..0.04 all over the 0.4 x 0.4 block:
  // several dozen groups overlap every small particle's neighbourhood.
  for (int i = 0; i < 200; ++i) s.large.push_back({uniform(-0.1f, 0.3f), uniform(-0.1f, 0.3f), 0.0f, 0.0f, uniform(0.012f, 0.04f)});
  s.dt = derive_physics(s).dt * 0.5f;
  Simulation reference(s, {Mode::reference, ""});
  reference.step();
  for (Mode mode : {Mode::cpu, Mode::hetero}) {
    for (int threads : {1, 2, 4}) {
      Simulation sim(s, {mode, "", threads, true});
      sim.step();
      ASSERT_EQ(test::first_difference(sim.particles(), reference.particles()), "")
          << mode_name(mode) << ", " << threads << " threads";
    }
  }
  // The contention is real: small particles with reactions from several groups.
  const PhysicsParams physics = derive_physics(s);
  SmallState small = initial_small_state(s);
  CellGrid cells;
  build_grid_reference(make_small_grid(s), small.position, small.id, cells);
  LargeParallel large(initial_large_state(s), small.position.size(), physics);
  const LargeState large_state = initial_large_state(s);
  std::vector<hs_contact> next_contacts(large_state.contacts.size());
  large.collide_without_small(large_state, next_contacts, {}, BodyContacts{});
  large.collide_with_small(large_state, view_of(small, cells));
  Loads external;
  external.assign_zero(small.position.size());
  large.merge(external.force, external.torque);
  const std::size_t reactions = large.reactions_last_step();
  EXPECT_GT(reactions, 3 * small.position.size());
  // Which small particles some large one touches, from the contact test
  // itself: a touched particle's reactions may cancel to +0, so its sums
  // cannot tell (and a -0 load plus that +0 is +0, not the load kept).
  std::vector<bool> touched(small.position.size(), false);
  for (std::size_t j = 0; j < small.position.size(); ++j)
    for (std::size_t i = 0; i < large_state.position.size(); ++i)
      if (hs_touching(small.position[j] - large_state.position[i], large_state.radius[i] + s.small_radius))
        touched[j] = true;
  for (std::size_t j = 0; j < small.position.size(); ++j)
    if (external.force[j].x != 0.0f || external.force[j].y != 0.0f || external.torque[j] != 0.0f) {
      ASSERT_TRUE(touched[j]) << "small particle " << j << " has reactions and touches no large one";
    }
  // Both kinds of -0 load below meet the merge: an untouched one (every
  // fifth particle's load is -0), which must stay -0, and a touched one.
  bool untouched_minus_zero = false, touched_minus_zero = false;
  for (std::size_t j = 0; j < small.position.size(); j += 5) (touched[j] ? touched_minus_zero : untouched_minus_zero) = true;
  EXPECT_TRUE(untouched_minus_zero);
  EXPECT_TRUE(touched_minus_zero);
  // The cpu mode's merge into the loads: load + merge()'s sum, bit for bit,
  // twice (its sums are zero again after each), with loads of -0 and of
  // other values, and the same count.
  std::mt19937 load_rng(8);
  for (int round = 0; round < 2; ++round) {
    Loads load, expected;
    load.assign_zero(small.position.size());
    for (std::size_t j = 0; j < small.position.size(); ++j) {
      if (j % 5 == 0) {
        load.force[j] = {-0.0f, -0.0f};
        load.torque[j] = -0.0f;
      } else {
        load.force[j] = {float(load_rng() % 2001) - 1000.0f, float(load_rng() % 2001) * 1e-3f};
        load.torque[j] = float(load_rng() % 2001) * 1e-7f;
      }
    }
    expected = load;
    for (std::size_t j = 0; j < small.position.size(); ++j) {
      expected.force[j] = load.force[j] + external.force[j];
      expected.torque[j] = load.torque[j] + external.torque[j];
    }
    const Loads before = load;
    large.merge_into(load);
    EXPECT_EQ(large.reactions_last_step(), reactions);
    for (std::size_t j = 0; j < small.position.size(); ++j) {
      // A particle no large one touches keeps its load as it was (-0
      // included): the integration adds +0 to every load.
      const Loads& want = touched[j] ? expected : before;
      ASSERT_EQ(std::memcmp(&load.force[j], &want.force[j], sizeof(hs_float2)), 0) << "round " << round << ", " << j;
      ASSERT_EQ(std::memcmp(&load.torque[j], &want.torque[j], sizeof(float)), 0) << "round " << round << ", " << j;
    }
  }
  Loads too_few;
  too_few.assign_zero(small.position.size() - 1);
  EXPECT_THROW(large.merge_into(too_few), std::logic_error);
}

// The pool's lists against its broadphase and grid search, bit for bit:
// built on one state, used on another where each small particle has moved
// up to 0.89 of the skin and each large one up to 0.44 (the most the
// rebuild rule lets them), with a small particle gone outside the grid, a
// large one reaching past its edge, and pairs that were on the same centre
// at the build (touching only once they part). The slots are shuffled, so
// ids are not slots. The loads, contact rows and merged reactions must be
// the same.
TEST(PoolLists, MatchTheBroadphaseAndTheGridBitForBit) {
  Scene scene = test::random_scene(44, 3000, 90, true, 0.3f);
  scene.neighbour_skin = 2.0f;  // the widest: the most motion, the most new contacts
  scene.large.push_back({-0.98f, 0.0f, 0.0f, 0.0f, 0.05f});  // past the grid's left edge
  scene.large.push_back({0.85f, 0.85f, 0.0f, 0.0f, 0.02f});   // two on one centre
  scene.large.push_back({0.85f, 0.85f, 0.0f, 0.0f, 0.03f});
  const PhysicsParams physics = derive_physics(scene);
  const float skin = physics.neighbour_skin;
  ASSERT_GT(skin, 0.0f);
  const hs_grid grid = make_small_grid(scene);
  SmallState built_small = initial_small_state(scene);
  const LargeState built_large = initial_large_state(scene);
  // A small particle on the centre of the pair of large ones pushed last.
  const std::size_t coincident_small = 7, coincident_large = built_large.position.size() - 2;
  built_small.position[coincident_small] = built_large.position[coincident_large];
  std::mt19937 rng(12);
  std::vector<std::uint32_t> order(built_small.position.size());
  std::iota(order.begin(), order.end(), 0u);
  std::shuffle(order.begin(), order.end(), rng);
  SmallOrderScratch scratch;
  apply_order(order, built_small, scratch);
  auto uniform = [&](float lo, float hi) { return lo + (hi - lo) * float(rng() >> 8) * (1.0f / 16777216.0f); };
  auto nudge = [&](hs_float2 p, float most) {
    const float angle = uniform(0.0f, 6.2831853f), length = most * std::sqrt(uniform(0.0f, 1.0f));
    return hs_float2{p.x + length * std::cos(angle), p.y + length * std::sin(angle)};
  };
  SmallState small = built_small;
  for (hs_float2& p : small.position) p = nudge(p, 0.89f * skin);
  small.position[5] = {-5.0f, 0.0f};
  LargeState large = built_large;
  for (hs_float2& p : large.position) p = nudge(p, 0.44f * skin);
  // Large-large pairs that touch only in the moved state: the lists must
  // have kept them from the build.
  auto touching_large_pairs = [&](const LargeState& l) {
    std::set<std::pair<std::size_t, std::size_t>> pairs;
    for (std::size_t i = 0; i < l.position.size(); ++i)
      for (std::size_t j = i + 1; j < l.position.size(); ++j)
        if (hs_touching(l.position[j] - l.position[i], l.radius[i] + l.radius[j])) pairs.insert({i, j});
    return pairs;
  };
  const auto before = touching_large_pairs(built_large), after = touching_large_pairs(large);
  const auto parted = std::pair{coincident_large, coincident_large + 1};
  EXPECT_TRUE(after.count(parted) && !before.count(parted)) << "the coincident large pair touches once parted";
  EXPECT_GE(std::count_if(after.begin(), after.end(), [&](const auto& p) { return !before.count(p); }), 2);

  struct Result {
    std::vector<hs_contact> rows;
    Loads loads, external;
  };
  // Both steps of a pool given the same lists' use: the first on the state
  // they were built on, the second on the moved one.
  auto two_steps = [&](LargeParallel::ListUses first, LargeParallel::ListUses second) {
    LargeParallel pool(built_large, small.position.size(), physics);
    Result result;
    result.external.assign_zero(small.position.size());
    auto one_step = [&](const SmallState& s, const LargeState& l, LargeParallel::ListUses use) {
      CellGrid cells;
      build_grid_reference(grid, s.position, s.id, cells);
      result.rows.assign(l.contacts.size(), hs_contact{});
      pool.collide_without_small(l, result.rows, {}, BodyContacts{}, use);
      pool.collide_with_small(l, view_of(s, cells));
      pool.merge(result.external.force, result.external.torque);
      EXPECT_EQ(pool.finish_contacts(), HS_NO_FAILURE);
    };
    one_step(built_small, built_large, first);
    one_step(small, large, second);
    result.loads = pool.loads();
    return std::pair{result, pool.reactions_last_step()};
  };
  using Use = LargeParallel::ListUse;
  using Uses = LargeParallel::ListUses;
  const auto [searched, reactions] = two_steps({}, {});
  const auto [listed, listed_reactions] = two_steps({Use::rebuild, Use::rebuild}, {Use::keep, Use::keep});
  EXPECT_GT(reactions, 100u) << "the moved state must have large-small contacts";
  // The coincident small one touches the large one once parted.
  const std::size_t slot = std::size_t(std::find(order.begin(), order.end(), coincident_small) - order.begin());
  EXPECT_NE(searched.external.force[slot].x, 0.0f);
  EXPECT_EQ(listed_reactions, reactions);
  auto same_bits = [](const auto& a, const auto& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof a[0]) == 0;
  };
  EXPECT_TRUE(same_bits(listed.loads.force, searched.loads.force));
  EXPECT_TRUE(same_bits(listed.loads.torque, searched.loads.torque));
  EXPECT_TRUE(same_bits(listed.external.force, searched.external.force));
  EXPECT_TRUE(same_bits(listed.external.torque, searched.external.torque));
  EXPECT_TRUE(same_bits(listed.rows, searched.rows));
  // The rule the steppers follow: a large particle past 0.45 of the skin
  // asks for both parts to be rebuilt; a rebuild of the small lists (their
  // drift, a new order) for the large-small part only.
  LargeParallel pool(built_large, small.position.size(), physics);
  EXPECT_EQ(pool.list_use(false, false, built_large), Uses{});
  EXPECT_EQ(pool.list_use(true, false, built_large), (Uses{Use::rebuild, Use::rebuild})) << "nothing built yet";
  std::vector<hs_contact> rows(built_large.contacts.size());
  pool.collide_without_small(built_large, rows, {}, BodyContacts{}, {Use::rebuild, Use::rebuild});
  EXPECT_EQ(pool.list_use(true, false, large), (Uses{Use::keep, Use::rebuild}))
      << "half built (the large-small part is missing)";
  CellGrid cells;
  build_grid_reference(grid, built_small.position, built_small.id, cells);
  pool.collide_with_small(built_large, view_of(built_small, cells));
  EXPECT_EQ(pool.list_use(true, false, large), (Uses{Use::keep, Use::keep}));
  EXPECT_EQ(pool.list_use(true, true, large), (Uses{Use::keep, Use::none})) << "a list that would live one step";
  LargeState outgrown = large;
  outgrown.position[3] = {built_large.position[3].x + 0.46f * skin, built_large.position[3].y};
  EXPECT_EQ(pool.list_use(true, false, outgrown), (Uses{Use::rebuild, Use::rebuild}));
  // The large-small part alone, rebuilt later from moved large particles:
  // each part measures the drift from its own build.
  pool.collide_without_small(large, rows, {}, BodyContacts{}, {Use::keep, Use::rebuild});
  pool.collide_with_small(large, view_of(built_small, cells));
  LargeState past_first = large;
  past_first.position[3] = {built_large.position[3].x + 0.46f * skin, built_large.position[3].y};
  const bool past_second = hs_list_outgrown(past_first.position[3], large.position[3],
                                            0.45f * skin * 0.45f * skin) != 0;
  EXPECT_EQ(pool.list_use(true, false, past_first).large, Use::rebuild);
  EXPECT_EQ(pool.list_use(true, false, past_first).small, past_second ? Use::rebuild : Use::keep);
  EXPECT_EQ(pool.list_builds(), 2);
  pool.forget_lists();
  EXPECT_EQ(pool.list_use(true, false, large), (Uses{Use::rebuild, Use::rebuild}));
  // Small lists rebuilt in steps running (a new order every step, with
  // sorting): the grid search serves the large-small part until they last
  // a step again; the large-large part does not depend on them.
  LargeParallel sorted(built_large, small.position.size(), physics);
  const std::pair<bool, Uses> steps[] = {{true, {Use::rebuild, Use::rebuild}}, {true, {Use::keep, Use::none}},
                                         {true, {Use::keep, Use::none}},       {false, {Use::keep, Use::rebuild}},
                                         {false, {Use::keep, Use::keep}},      {true, {Use::keep, Use::rebuild}},
                                         {true, {Use::keep, Use::none}}};
  for (const auto& [small_rebuilt, expected_uses] : steps) {
    const Uses uses = sorted.list_use(true, small_rebuilt, built_large);
    EXPECT_EQ(uses, expected_uses) << "after " << sorted.list_builds() << " builds";
    sorted.collide_without_small(built_large, rows, {}, BodyContacts{}, uses);
    sorted.collide_with_small(built_large, view_of(built_small, cells));
  }
}

// The cpu mode's gather (a cell-ordered copy, four-wide tests, walls four
// at a time) against hs_small_force, the function the kernels and the
// reference call, bit for bit: on crowded cells (row runs longer than one
// test), sparse ones, coincident particles, a particle outside the grid,
// one with a NaN velocity, particles in the grid's four corner cells (whose
// runs are clipped, and one of whose rows lies outside), six walls (a full
// batch and a partial one), with the slots in id order and shuffled (the
// build's id sort), and over the build's row window and a grid without one
// (the reference build's).
// The same bits, or both NaN. IEEE 754 leaves a NaN result's sign and
// payload to the implementation, and a compiler may commute an addition's
// operands, which then passes on the other operand's NaN. A NaN force is a
// blow-up, reported and never kept, so its being NaN is the whole result.
bool same_bits_or_both_nan(float a, float b) {
  return std::memcmp(&a, &b, sizeof a) == 0 || (std::isnan(a) && std::isnan(b));
}

TEST(CpuGather, MatchesTheSharedGatherBitForBit) {
  std::mt19937 rng(5);
  auto uniform = [&](float lo, float hi) { return lo + (hi - lo) * float(rng() >> 8) * (1.0f / 16777216.0f); };
  const hs_grid grid{0.0f, 0.0f, 100.0f, 24, 24};  // 1 cm cells, a 24 cm square
  SmallState small;
  auto add = [&](float x, float y) {
    small.position.push_back({x, y});
    small.velocity.push_back({uniform(-0.5f, 0.5f), uniform(-0.5f, 0.5f)});
    small.id.push_back(std::int32_t(small.id.size()));
    small.angle.push_back(0.0f);
    small.angular_velocity.push_back(uniform(-20.0f, 20.0f));
  };
  for (int k = 0; k < 900; ++k) add(uniform(0.011f, 0.1f), uniform(0.011f, 0.2f));  // about 1.3 per cell, on two walls
  for (int k = 0; k < 150; ++k) add(uniform(0.12f, 0.22f), uniform(0.02f, 0.22f));  // sparse
  add(small.position[7].x, small.position[7].y);  // coincident with another
  add(-1.0f, 0.1f);                                // outside the grid
  for (const float x : {0.004f, 0.236f})
    for (const float y : {0.004f, 0.236f}) add(x, y), add(x + 0.002f, y + 0.003f);  // corner cells, touching
  small.velocity[40] = {std::nanf(""), 0.0f};
  std::vector<hs_wall> walls;
  const float segments[6][4] = {{0.01f, 0.01f, 0.23f, 0.01f}, {0.23f, 0.01f, 0.23f, 0.23f},
                                {0.23f, 0.23f, 0.01f, 0.23f}, {0.01f, 0.23f, 0.01f, 0.01f},
                                {0.05f, 0.0f, 0.15f, 0.24f},  {0.0f, 0.12f, 0.24f, 0.125f}};
  for (const auto& seg : segments) {
    hs_wall w{};
    w.ax = seg[0], w.ay = seg[1], w.bx = seg[2], w.by = seg[3];
    const float ex = w.bx - w.ax, ey = w.by - w.ay;
    w.inv_length2 = 1.0f / (ex * ex + ey * ey);
    w.vx = 0.1f, w.angular_velocity = 0.7f, w.pivot_x = 0.12f, w.pivot_y = 0.12f;
    walls.push_back(w);
  }
  hs_small_params params{};
  params.grid = grid;
  params.radius = 0.005f;
  params.inv_mass = 1.0f / 0.0785f;
  params.stiffness = 2e5f;
  params.damping_pair = 3.1f;
  params.damping_wall = 4.4f;
  params.friction = 0.2f;
  params.dt = 2e-5f;
  params.inv_dt = 1.0f / params.dt;
  params.count = int(small.position.size());
  params.wall_count = int(walls.size());
  Material material{2e5f, 0.5f, 0.2f};
  material.rolling_friction = 0.1f;
  params.law = contact_law(material);
  params.law.dt = params.dt;
  params.law.inv_dt = params.inv_dt;
  {
    // A history to continue: one reference gather from empty rows.
    small.contacts = empty_contact_table(small.position.size(), HS_SMALL_CONTACTS);
    CellGrid cells;
    build_grid_reference(grid, small.position, small.id, cells);
    std::vector<hs_contact> rows(small.contacts.size());
    Loads loads;
    small_forces_reference(small, rows, cells, walls, BodyContacts{}, params, loads);
    small.contacts = rows;
  }
  for (bool shuffled : {false, true}) {
    SmallState state = small;
    if (shuffled) {
      std::vector<std::uint32_t> order(state.id.size());
      for (std::size_t k = 0; k < order.size(); ++k) order[k] = std::uint32_t(k);
      std::shuffle(order.begin(), order.end(), rng);
      SmallOrderScratch scratch;
      apply_order(order, state, scratch);
    }
    CellGrid cells;
    build_grid_parallel(grid, state.position, state.id, cells);
    CellGrid reference_cells;
    build_grid_reference(grid, state.position, state.id, reference_cells);
    ASSERT_EQ(cells.cell_particles, reference_cells.cell_particles) << "shuffled " << shuffled;
    unsigned int longest_run = 0;
    for (std::size_t c = 0; c + 2 < cells.cell_count.size(); ++c)
      longest_run = std::max(longest_run, cells.cell_count[c] + cells.cell_count[c + 1] + cells.cell_count[c + 2]);
    EXPECT_GT(longest_run, 8u);  // some rows take three or more four-wide tests
    EXPECT_EQ(cells.outside_count, 1);
    CellOrderedCopy copy;
    fill_cell_ordered_copy(state, cells, walls, params.radius, copy);
    Loads loads;
    std::vector<hs_contact> rows(state.contacts.size()), expected_rows(state.contacts.size());
    small_forces_parallel(state, rows, cells, BodyContacts{}, params, copy, loads);
    int touched = 0, nan_forces = 0, spun = 0;
    for (std::size_t i = 0; i < state.position.size(); ++i) {
      const hs_disk_sum sum =
          hs_small_force(int(i), state.position.data(), state.velocity.data(), state.angular_velocity.data(),
                         state.id.data(), cells.cell_of.data(), cells.cell_start.data(), cells.cell_count.data(),
                         cells.cell_particles.data(), walls.data(), params, state.contacts.data(),
                         expected_rows.data());
      const hs_float2 expected = sum.force;
      ASSERT_TRUE(same_bits_or_both_nan(expected.x, loads.force[i].x) &&
                  same_bits_or_both_nan(expected.y, loads.force[i].y))
          << "slot " << i << " (id " << state.id[i] << "), shuffled " << shuffled << ": " << expected.x << ", "
          << expected.y << " against " << loads.force[i].x << ", " << loads.force[i].y;
      ASSERT_TRUE(same_bits_or_both_nan(sum.torque, loads.torque[i])) << "slot " << i;
      touched += expected.x != 0.0f || expected.y != 0.0f;
      nan_forces += std::isnan(expected.x);
      spun += sum.torque != 0.0f && !std::isnan(sum.torque);
    }
    for (std::size_t k = 0; k < rows.size(); ++k)
      ASSERT_TRUE(rows[k].key == expected_rows[k].key && same_bits_or_both_nan(rows[k].shear, expected_rows[k].shear) &&
                  same_bits_or_both_nan(rows[k].roll, expected_rows[k].roll))
          << "contact table entry " << k << ", shuffled " << shuffled;
    // Each corner pair met: a corner particle's row holds its partner's id.
    const std::int32_t first_corner = std::int32_t(state.position.size()) - 8;  // the last eight added
    for (std::size_t i = 0; i < state.position.size(); ++i) {
      if (state.id[i] < first_corner) continue;
      const std::int32_t partner = first_corner + ((state.id[i] - first_corner) ^ 1);
      bool met = false;
      for (std::size_t k = 0; k < HS_SMALL_CONTACTS && rows[i * HS_SMALL_CONTACTS + k].key != HS_NO_CONTACT; ++k)
        met = met || rows[i * HS_SMALL_CONTACTS + k].key == partner;
      EXPECT_TRUE(met) << "corner particle " << state.id[i] << " and its partner " << partner;
    }
    {
      // The same gather over the reference build's grid, which has no row window.
      CellOrderedCopy unwindowed;
      fill_cell_ordered_copy(state, reference_cells, walls, params.radius, unwindowed);
      Loads unwindowed_loads;
      std::vector<hs_contact> unwindowed_rows(state.contacts.size());
      small_forces_parallel(state, unwindowed_rows, reference_cells, BodyContacts{}, params, unwindowed,
                            unwindowed_loads);
      ASSERT_EQ(std::memcmp(unwindowed_loads.force.data(), loads.force.data(), loads.force.size() * sizeof(hs_float2)),
                0);
      ASSERT_EQ(std::memcmp(unwindowed_rows.data(), rows.data(), rows.size() * sizeof(hs_contact)), 0);
    }
    EXPECT_GT(spun, 800);  // the tangential springs and rolling torques were exercised
    EXPECT_GT(touched, 800);    // the test saw contacts, not just zeros
    EXPECT_GT(nan_forces, 0);   // the NaN velocity reached its neighbours, as in the reference
  }
}

// The cpu gather computes a disk's small-small contacts four at a time
// (EqualDiskSprings::loads): each lane must give hs_add_disk_contact's load
// and history, bit for bit, under every branch of the spring law: the
// normal speed capped both ways and not, the tangential and rolling springs
// within Coulomb's limit and cut back either way, no friction, no rolling
// resistance, a tangential stiffness of zero, a damping past k dt (where a
// fast parting pulls), and a NaN velocity.
TEST(CpuGather, FourContactsAtOnceGiveTheScalarLawsBits) {
  std::mt19937 rng(31);
  auto uniform = [&](float lo, float hi) { return lo + (hi - lo) * float(rng() >> 8) * (1.0f / 16777216.0f); };
  const float radius = 0.005f;
  Material material{2e5f, 0.5f, 0.4f};
  material.rolling_friction = 0.1f;
  const hs_contact_law base = [&] {
    hs_contact_law law = contact_law(material);
    law.dt = 2e-5f;
    law.inv_dt = 1.0f / law.dt;
    return law;
  }();
  struct Variant {
    const char* what;
    hs_contact_law law;
    float damping;
  };
  // The scenes' damping; and one past k dt, where a fast parting pulls
  // (the repulsion negative, its magnitude the normal load).
  std::vector<Variant> variants{{"spring law", base, 3.1f}, {"strong damping", base, 12.0f}};
  variants.push_back({"no friction", base, 3.1f});
  variants.back().law.friction = 0.0f;
  variants.push_back({"no rolling resistance", base, 3.1f});
  variants.back().law.rolling_friction = 0.0f;
  variants.push_back({"no tangential stiffness", base, 3.1f});
  variants.back().law.tangential_stiffness = 0.0f;
  for (const Variant& variant : variants) {
    const EqualDiskSprings springs(radius, variant.damping, variant.law);
    int approaching_capped = 0, parting_capped = 0, pulling = 0, sliding = 0, rolling_cut = 0;
    for (int round = 0; round < 4000; ++round) {
      ContactBatch batch;
      const float omega_i = uniform(-200.0f, 200.0f);
      for (unsigned int k = 0; k < kContactLanes; ++k) {
        const float angle = uniform(-3.14159f, 3.14159f);
        // Overlaps from a hair to a fifth of a radius, spread in log; speeds
        // from creeping (the dashpot's cap never reached) to fast (reached
        // both ways).
        const float dist = 2.0f * radius - 0.2f * radius * std::pow(10.0f, uniform(-6.0f, 0.0f));
        const float speed = round % 3 == 0 ? uniform(-1e-4f, 1e-4f) : uniform(-3.0f, 3.0f);
        batch.dx[k] = dist * std::cos(angle);
        batch.dy[k] = dist * std::sin(angle);
        batch.vx[k] = speed * uniform(-1.0f, 1.0f);
        batch.vy[k] = speed * uniform(-1.0f, 1.0f);
        batch.omega_j[k] = uniform(-200.0f, 200.0f);
        batch.shear[k] = round % 2 == 0 ? 0.0f : uniform(-2e-4f, 2e-4f);
        batch.roll[k] = round % 2 == 0 ? 0.0f : uniform(-0.05f, 0.05f);
      }
      if (round == 7) batch.vx[2] = std::nanf("");
      ContactBatchLoads loads;
      springs.loads(batch, omega_i, loads);
      for (unsigned int k = 0; k < kContactLanes; ++k) {
        const hs_contact old_row[1] = {{17, batch.shear[k], batch.roll[k]}};
        hs_contact new_row[1] = {};
        hs_disk_sum sum = hs_disk_sum_begin(old_row, new_row, 0, 1);
        const hs_float2 d{batch.dx[k], batch.dy[k]};
        ASSERT_TRUE(hs_touching(d, 2.0f * radius));
        const hs_contact_load load = hs_add_disk_contact(&sum, 17, d, hs_float2{batch.vx[k], batch.vy[k]}, radius,
                                                         radius, omega_i, batch.omega_j[k], springs.damping(), variant.law);
        const auto where = [&] { return std::string(variant.what) + ", round " + std::to_string(round) + ", lane " + std::to_string(k); };
        ASSERT_TRUE(same_bits_or_both_nan(load.force.x, loads.fx[k]) && same_bits_or_both_nan(load.force.y, loads.fy[k]))
            << where() << ": " << load.force.x << ", " << load.force.y << " against " << loads.fx[k] << ", " << loads.fy[k];
        ASSERT_TRUE(same_bits_or_both_nan(load.tangential, loads.tangential[k])) << where();
        ASSERT_TRUE(same_bits_or_both_nan(load.rolling, loads.rolling[k])) << where();
        ASSERT_TRUE(same_bits_or_both_nan(new_row[0].shear, loads.shear[k])) << where();
        ASSERT_TRUE(same_bits_or_both_nan(new_row[0].roll, loads.roll[k])) << where();
        // Which branches the lane reached.
        const float dist = std::sqrt(d.x * d.x + d.y * d.y);
        const float v_n = (batch.vx[k] * d.x + batch.vy[k] * d.y) / dist;  // > 0: parting
        const float v_cap = (2.0f * radius - dist) * variant.law.inv_dt;
        approaching_capped += v_n < -1.01f * v_cap;
        parting_capped += v_n > 1.01f * v_cap;
        const float along_n = (load.force.x * d.x + load.force.y * d.y) / dist;  // -repulsion + 0 (t is normal to n)
        pulling += along_n > 0.0f;
        const float normal_load = std::abs(along_n);
        sliding += variant.law.friction > 0.0f && std::abs(load.tangential) >= 0.999f * variant.law.friction * normal_load;
        rolling_cut += variant.law.rolling_friction > 0.0f && load.rolling != 0.0f &&
                       std::abs(load.rolling) >= 0.999f * variant.law.rolling_friction * radius * 0.5f * normal_load;
      }
    }
    // Each branch the variant's law has was reached, in many lanes.
    EXPECT_GT(approaching_capped, 3000) << variant.what;
    EXPECT_GT(parting_capped, 3000) << variant.what;
    if (variant.damping > variant.law.stiffness * variant.law.dt) {
      EXPECT_GT(pulling, 1000) << variant.what;
    }
    if (variant.law.friction > 0.0f) {
      EXPECT_GT(sliding, 2000) << variant.what;
    }
    if (variant.law.rolling_friction > 0.0f && variant.law.friction > 0.0f) {
      EXPECT_GT(rolling_cut, 1000) << variant.what;
    }
  }
}

// hs_history_of's first probe (the contact where last step's order puts
// it) must find what a plain search of the row finds: the one entry with
// the key before the row's end marker, or none. Rows of random widths and
// fills, stale entries past the marker (some with the key sought), and
// every start the search may be left at, the row's width included.
TEST(ContactHistory, TheFirstProbeFindsWhatASearchOfTheRowFinds) {
  std::mt19937 rng(41);
  int found = 0, found_first = 0, missed = 0, stale_keys = 0;
  for (int round = 0; round < 20000; ++round) {
    const int width = 1 + int(rng() % 12), live = int(rng() % unsigned(width + 1));
    const auto row_width = static_cast<std::size_t>(width);
    std::vector<hs_contact> old_row(row_width), new_row(row_width);
    std::vector<int> keys(40);
    std::iota(keys.begin(), keys.end(), 100);
    std::shuffle(keys.begin(), keys.end(), rng);
    for (int k = 0; k < width; ++k)
      old_row[std::size_t(k)] = {k < live ? keys[std::size_t(k)] : k == live ? HS_NO_CONTACT : keys[rng() % 40],
                                 float(k) + 0.25f, -float(k)};
    // The search is left after the entry found last: at most at the end
    // marker's place, or at the row's width where the row is full.
    const int start = int(rng() % unsigned(live + 1));
    // A third of the keys at the start (the first probe's find), a third
    // elsewhere in the live entries, a third anywhere.
    const unsigned int pick = rng() % 3;
    const int key = pick == 0 && start < live ? keys[std::size_t(start)]
                    : pick == 1 && live > 0   ? keys[rng() % unsigned(live)]
                                              : keys[rng() % 40];
    int expected = -1;
    for (int k = 0; k < live; ++k)
      if (old_row[std::size_t(k)].key == key) expected = k;
    for (int k = live + 1; k < width; ++k) stale_keys += old_row[std::size_t(k)].key == key;
    hs_contact_rows rows = hs_rows_begin(old_row.data(), new_row.data(), 0, width);
    rows.next_old = start;
    const hs_contact c = hs_history_of(&rows, key);
    ASSERT_EQ(c.key, key);
    if (expected < 0) {
      ++missed;
      ASSERT_EQ(c.shear, 0.0f) << "round " << round;
      ASSERT_EQ(c.roll, 0.0f) << "round " << round;
    } else {
      ++found;
      found_first += expected == start;
      ASSERT_EQ(c.shear, float(expected) + 0.25f) << "round " << round;
      ASSERT_EQ(c.roll, -float(expected)) << "round " << round;
      ASSERT_EQ(rows.next_old, expected + 1) << "round " << round;
    }
  }
  EXPECT_GT(found, 6000);
  EXPECT_GT(found_first, 3000);
  EXPECT_GT(found - found_first, 3000);
  EXPECT_GT(missed, 3000);
  EXPECT_GT(stale_keys, 500);  // stale entries holding the key sought, which must not be found
}

// The cpu mode keeps its contact tables' row lengths (ContactRowLengths),
// reading no line of an empty row and writing no end marker already in its
// place. Every row must still end where the reference's does, with the
// same entries: through contacts that come and go, the bodies' contacts
// continuing rows, a new slot order, and a restored state (which the
// lengths cannot describe).
TEST(ContactRowLengths, EveryRowEndsWhereTheReferencesEnds) {
  // Each particle's row, by id, up to its end marker.
  const auto rows_by_id = [](Simulation& sim) {
    const SimulationState state = sim.state();
    std::vector<std::vector<hs_contact>> rows(state.small.id.size());
    for (std::size_t slot = 0; slot != state.small.id.size(); ++slot) {
      const hs_contact* row = state.small.contacts.data() + slot * HS_SMALL_CONTACTS;
      std::vector<hs_contact>& out = rows[std::size_t(state.small.id[slot])];
      for (int k = 0; k != HS_SMALL_CONTACTS && row[k].key != HS_NO_CONTACT; ++k) out.push_back(row[k]);
    }
    return rows;
  };
  const auto same = [](const hs_contact& a, const hs_contact& b) { return std::memcmp(&a, &b, sizeof a) == 0; };
  const Scene tank = test::tank_with_bodies();  // rocking, with bodies in the grains
  const Scene random = test::random_scene(41, 3000, 60, true, 0.4f);
  struct Case {
    const Scene* scene;
    int threads;
    SortMode sort;
    int start;  // steps before the comparison
    const char* what;
  };
  for (const Case& c : {Case{&tank, 2, SortMode::off, 1500, "tank with bodies"},
                        Case{&random, 1, SortMode::off, 1500, "random, 1 thread"},
                        Case{&random, 2, SortMode::incremental, 1500, "random, sorted"},
                        Case{&random, 2, SortMode::off, 350, "random, landing"}}) {
    // From the cpu mode's state `start` steps in (the mode tests above hold
    // it to the reference's bits): landed, or landing, where most rows are
    // empty and the gather skips them.
    Simulation landing(*c.scene, {Mode::cpu, "", 0, true});
    test::run(landing, c.start);
    Simulation sim(*c.scene, {Mode::cpu, "", c.threads, true, c.sort});
    Simulation reference(*c.scene, {Mode::reference, ""});
    sim.restore(landing.state());
    reference.restore(landing.state());
    // Rows shorter than two steps before, entries compared, entries of
    // bodies, and rows empty two steps running (which the gather skips).
    long long ended = 0, held = 0, on_bodies = 0, stayed_empty = 0;
    SimulationState rewind;
    std::vector<std::size_t> length_before(reference.state().small.id.size()), length_now = length_before;
    for (int step = 1; step <= 90; ++step) {
      sim.step();
      reference.step();
      // Back to an earlier state, in both: tables the lengths do not describe.
      if (step == 30) rewind = reference.state();
      if (step == 45) {
        sim.restore(rewind);
        reference.restore(rewind);
      }
      ASSERT_EQ(test::first_difference(sim.particles(), reference.particles()), "")
          << c.what << ", step " << step;
      const auto got = rows_by_id(sim), want = rows_by_id(reference);
      ASSERT_EQ(got.size(), want.size());
      for (std::size_t id = 0; id != want.size(); ++id) {
        ASSERT_EQ(got[id].size(), want[id].size()) << c.what << ": particle " << id << ", step " << step;
        for (std::size_t k = 0; k != want[id].size(); ++k) {
          ASSERT_TRUE(same(got[id][k], want[id][k])) << c.what << ": particle " << id << ", entry " << k << ", step " << step;
          on_bodies += (want[id][k].key & ~0xFFFFFFF) == HS_KEY_SHAPE;
        }
        held += static_cast<long long>(want[id].size());
        if (step > 2 && want[id].size() < length_before[id]) ++ended;
        if (step > 2 && want[id].empty() && length_now[id] == 0) ++stayed_empty;
        length_before[id] = length_now[id];
        length_now[id] = want[id].size();
      }
    }
    EXPECT_GT(held, 10000) << c.what << ": the rows held contacts";
    EXPECT_GT(ended, 50) << c.what << ": rows became shorter than two steps before, where a marker is written again";
    if (c.scene == &tank) {
      EXPECT_GT(on_bodies, 100) << c.what << ": rows continued by the bodies' contacts";
    }
    if (c.start < 1000) {
      EXPECT_GT(stayed_empty, 10000) << c.what << ": rows that stayed empty";
    }
  }
}

// The cpu gather skips the walls' tests in cells that the copy says no
// wall's line can reach (CellOrderedCopy::walls_near). That must never skip
// a particle whose first wall test (hs_add_wall_contact's distance to the
// line) would pass: checked for walls at every slope, nearly level ones,
// ones ending outside the grid and a tiny one, with particles packed
// densely and placed just inside each line's reach, at two radii (one
// wider than a cell, which the marks' margin alone would not cover).
TEST(CpuGather, MarksEveryCellAWallMayReach) {
  std::mt19937 rng(11);
  auto uniform = [&](float lo, float hi) { return lo + (hi - lo) * float(rng() >> 8) * (1.0f / 16777216.0f); };
  const hs_grid grid{-0.12f, 0.0f, 100.0f, 24, 24};  // 1 cm cells over [-0.12, 0.12] x [0, 0.24]
  std::vector<hs_wall> walls;
  auto wall = [&](float ax, float ay, float bx, float by) {
    hs_wall w{};
    w.ax = ax, w.ay = ay, w.bx = bx, w.by = by;
    const float ex = bx - ax, ey = by - ay;
    w.inv_length2 = 1.0f / (ex * ex + ey * ey);
    walls.push_back(w);
  };
  wall(-0.1f, 0.02f, 0.1f, 0.02f);          // level
  wall(0.1f, 0.0f, 0.1f, 0.24f);            // upright
  wall(-0.2f, 0.1f, 0.2f, 0.1000001f);      // nearly level, past both edges
  wall(-0.05f, -0.3f, 0.02f, 0.5f);         // steep, past the bottom and top
  wall(0.0f, 0.2f, 0.0000004f, 0.2000003f);  // tiny
  for (int k = 0; k < 6; ++k) {             // rocked, as a tank's walls are
    const float angle = uniform(-3.2f, 3.2f), cx = uniform(-0.1f, 0.1f), cy = uniform(0.02f, 0.22f);
    wall(cx - 0.3f * std::cos(angle), cy - 0.3f * std::sin(angle), cx + 0.3f * std::cos(angle),
         cy + 0.3f * std::sin(angle));
  }
  for (const float radius : {0.005f, 0.03f}) {
    SmallState state;
    auto add = [&](hs_float2 p) {
      state.position.push_back(p);
      state.velocity.push_back({0.0f, 0.0f});
      state.id.push_back(std::int32_t(state.id.size()));
      state.angle.push_back(0.0f);
      state.angular_velocity.push_back(0.0f);
    };
    for (int k = 0; k < 20000; ++k) add({uniform(-0.12f, 0.12f), uniform(0.0f, 0.24f)});
    for (const hs_wall& w : walls) {  // on both sides of the line, just inside its reach
      const float ex = w.bx - w.ax, ey = w.by - w.ay, length = std::sqrt(ex * ex + ey * ey);
      for (int k = 0; k < 400; ++k) {
        const float t = uniform(-1.0f, 2.0f), side = k % 2 ? 1.0f : -1.0f;
        const float d = side * radius * (1.0f - 1e-4f);
        add({w.ax + t * ex - d * ey / length, w.ay + t * ey + d * ex / length});
      }
    }
    state.contacts = empty_contact_table(state.position.size(), HS_SMALL_CONTACTS);
    CellGrid cells;
    build_grid_parallel(grid, state.position, state.id, cells);
    CellOrderedCopy copy;
    fill_cell_ordered_copy(state, cells, walls, radius, copy);
    int reached = 0;
    for (std::size_t i = 0; i < state.position.size(); ++i) {
      const int c = cells.cell_of[i];
      if (c < 0) continue;
      const hs_float2 p = state.position[i];
      for (std::size_t k = 0; k < walls.size(); ++k) {
        const hs_wall& w = walls[k];
        const float cross = (w.bx - w.ax) * (p.y - w.ay) - (w.by - w.ay) * (p.x - w.ax);
        if (cross * cross * w.inv_length2 >= radius * radius) continue;  // ruled out, as the gather rules it out
        ++reached;
        ASSERT_TRUE(copy.walls_may_reach(c, grid.nx))
            << "radius " << radius << ": wall " << k << " reaches the particle at (" << p.x << ", " << p.y
            << ") in cell " << c << ", which is not marked";
      }
    }
    EXPECT_GT(reached, 8000);  // the walls' reach was sampled, densely
    if (radius == 0.005f) {
      // The marks leave most cells out: the level and the upright wall alone
      // mark at most five rows and five columns (a cell and a half each side
      // of the line), the rest of the grid is free of walls.
      std::vector<hs_wall> two(walls.begin(), walls.begin() + 2);
      fill_cell_ordered_copy(state, cells, two, radius, copy);
      int marked = 0;
      for (int c = 0; c < grid.nx * grid.ny; ++c) marked += copy.walls_may_reach(c, grid.nx);
      EXPECT_LE(marked, 5 * grid.nx + 5 * grid.ny);
      EXPECT_GE(marked, grid.nx + grid.ny);  // both walls' cells at least
    }
  }
}

// The cpu step updates last step's grid where few particles changed cell
// (update_grid_parallel): the grid the counting sort builds, bit for bit,
// after moves to neighbouring and distant cells, many into one cell and many
// out of one, with ids in slot order and shuffled, over part of the grid's
// rows and all of them, with one particle outside the grid all along.
// Where the update cannot serve (a move to the outside, the window of rows
// moved, too many moves)
// it says so and leaves the grid as it was. The cell-ordered copy's row runs,
// found again only where an update changed cells, are those of a fresh fill.
void expect_same_grid(const CellGrid& got, const CellGrid& want, const std::string& what) {
  ASSERT_EQ(got.cell_particles, want.cell_particles) << what;
  ASSERT_EQ(got.cell_count, want.cell_count) << what;
  ASSERT_EQ(got.cell_start, want.cell_start) << what;
  ASSERT_EQ(got.cell_of, want.cell_of) << what;
  ASSERT_EQ(got.outside_count, want.outside_count) << what;
  ASSERT_EQ(got.first_outside, want.first_outside) << what;
  ASSERT_EQ(got.window_first, want.window_first) << what;
  ASSERT_EQ(got.window_last, want.window_last) << what;
}

TEST(CpuGridUpdate, MovesGiveTheGridTheBuildGivesBitForBit) {
  std::mt19937 rng(31);
  const hs_grid grid{0.0f, 0.0f, 100.0f, 60, 40};  // 1 cm cells
  const auto centre = [](int x, int y, float jitter) {
    return hs_float2{(float(x) + 0.5f + jitter) * 0.01f, (float(y) + 0.5f + jitter) * 0.01f};
  };
  const auto coin = [&](int n) { return int(rng() % unsigned(n)); };
  int updated = 0, refused = 0, moves_applied = 0, runs_updated = 0;
  hs_wall wall{};  // a sloping wall across the grid: its marks are found every step
  wall.ax = 0.0f, wall.ay = 0.05f, wall.bx = 0.6f, wall.by = 0.3f;
  wall.inv_length2 = 1.0f / (0.6f * 0.6f + 0.25f * 0.25f);
  const std::vector<hs_wall> walls{wall};
  // Rows 5 to 34 of 40, and every row: the row runs' clips at the grid's
  // first and last cells.
  for (const auto& [low, high] : {std::pair{5, 34}, std::pair{0, 39}})
  for (const bool shuffled_ids : {false, true}) {
    const std::size_t n = 4000;
    std::vector<hs_float2> position(n);
    std::vector<std::int32_t> id(n);
    for (std::size_t i = 0; i < n; ++i) id[i] = std::int32_t(i);
    if (shuffled_ids) std::shuffle(id.begin(), id.end(), rng);
    // Rows low to high: the window. Its edge rows keep particles that never
    // move, and one particle stays outside the grid throughout.
    for (std::size_t i = 0; i < n; ++i) {
      const int y = i < 120 ? (i % 2 ? low : high) : low + coin(high - low + 1);
      position[i] = centre(coin(60), y, 0.1f * float(coin(7) - 3));
    }
    position[119] = {-0.5f, 0.1f};
    CellGrid grid_kept;
    build_grid_parallel(grid, position, id, grid_kept);
    GridUpdateScratch scratch;
    CellOrderedCopy copy_kept;
    // The test's own limit, above the step's n / kGridUpdateShare so that
    // rounds of up to 200 moves are served and the 400-move rounds refused.
    const std::size_t most_moved = 300;
    for (int round = 0; round < 300; ++round) {
      std::vector<hs_float2> next = position;
      const int moves = round % 10 == 9 ? 400 : 1 + coin(round % 3 == 0 ? 200 : 12);
      const int pile_x = coin(60), pile_y = low + 1 + coin(high - low - 1);
      for (int m = 0; m < moves; ++m) {
        const std::size_t i = 120 + std::size_t(coin(int(n) - 120));
        const int cx = int(position[i].x * 100.0f), cy = int(position[i].y * 100.0f);
        switch (coin(4)) {
          case 0:  // a neighbouring cell, clipped to the grid and the window
            next[i] = centre(std::clamp(cx + coin(3) - 1, 0, 59), std::clamp(cy + coin(3) - 1, low, high), 0.2f);
            break;
          case 1:  // anywhere in the window
            next[i] = centre(coin(60), low + coin(high - low + 1), -0.2f);
            break;
          case 2:  // into one cell, many of them
            next[i] = centre(pile_x, pile_y, 0.1f * float(coin(5) - 2));
            break;
          default:  // a move within its cell
            next[i] = centre(cx, cy, 0.3f);
        }
      }
      const bool to_outside = round % 25 == 24, window_moves = high < 39 && round % 25 == 12;
      if (to_outside) next[200] = {-1.0f, 0.1f};
      if (window_moves) next[201] = centre(3, 36, 0.0f);
      // The moves, as the integration finds them: against the kept grid's cells.
      KnownCells known;
      known.previous = &grid_kept.cell_of;
      SmallState current;
      current.position = position;
      current.velocity.resize(n);
      for (std::size_t i = 0; i < n; ++i) current.velocity[i] = (next[i] - position[i]) * (1.0f / 1e-3f);
      current.id = id;
      current.angle.assign(n, 0.0f);
      current.angular_velocity.assign(n, 0.0f);
      Loads no_force;
      no_force.assign_zero(n);
      PhysicsParams physics{};
      physics.small_inv_mass = 1.0f;
      physics.dt = 1e-3f;
      physics.small_radius = 1.0f;
      SmallState integrated;
      integrate_small_parallel(current, no_force, physics, integrated, &grid, &known);
      std::vector<unsigned int> found(known.moves().begin(), known.moves().end());
      std::sort(found.begin(), found.end());
      std::vector<unsigned int> expected;
      for (std::size_t i = 0; i < n; ++i)
        if (known.cell_of[i] != grid_kept.cell_of[i]) expected.push_back(unsigned(i));
      ASSERT_EQ(found, expected) << "round " << round;
      CellGrid want;
      build_grid_parallel(grid, integrated.position, id, want);
      CellGrid got = grid_kept;
      std::vector<int> previous = got.cell_of;
      got.cell_of = known.cell_of;
      const std::string what = std::string(shuffled_ids ? "shuffled ids" : "ids in slot order") + ", round " +
                               std::to_string(round) + ", " + std::to_string(expected.size()) + " moved";
      const bool applied = update_grid_parallel(id, previous, known.moves(), known.survey, scratch, got, most_moved);
      if (applied) {
        ASSERT_FALSE(to_outside || window_moves) << what;
        expect_same_grid(got, want, what);
        ++updated;
        moves_applied += int(expected.size());
        runs_updated += copy_kept.runs_version == got.updated_from;
        if (round % 10 == 0) {
          // The reference build over the updated grid's memory keeps none of
          // the update's record: a copy of its predecessor is filled afresh.
          CellGrid rebuilt = got;
          build_grid_reference(grid, integrated.position, id, rebuilt);
          CellOrderedCopy kept_for_rebuilt = copy_kept, fresh_for_rebuilt;
          fill_cell_ordered_copy(integrated, rebuilt, walls, 0.005f, kept_for_rebuilt);
          fill_cell_ordered_copy(integrated, rebuilt, walls, 0.005f, fresh_for_rebuilt);
          ASSERT_EQ(kept_for_rebuilt.row_runs.size(), fresh_for_rebuilt.row_runs.size()) << what;
          ASSERT_EQ(std::memcmp(kept_for_rebuilt.row_runs.data(), fresh_for_rebuilt.row_runs.data(),
                                fresh_for_rebuilt.row_runs.size() * sizeof(CellOrderedCopy::SlotRange)),
                    0)
              << what << ", the reference build";
        }
        fill_cell_ordered_copy(integrated, got, walls, 0.005f, copy_kept);
        CellOrderedCopy fresh;
        fill_cell_ordered_copy(integrated, want, walls, 0.005f, fresh);
        ASSERT_EQ(copy_kept.first_run_row, fresh.first_run_row) << what;
        ASSERT_EQ(copy_kept.row_runs.size(), fresh.row_runs.size()) << what;
        ASSERT_EQ(std::memcmp(copy_kept.row_runs.data(), fresh.row_runs.data(),
                              fresh.row_runs.size() * sizeof(CellOrderedCopy::SlotRange)),
                  0)
            << what;
        ASSERT_EQ(copy_kept.walls_near, fresh.walls_near) << what;
      } else {
        ASSERT_TRUE(to_outside || window_moves || expected.size() > most_moved) << what;
        got.cell_of = previous;
        expect_same_grid(got, grid_kept, what + ", refused");
        ++refused;
      }
      if (to_outside || window_moves) continue;  // the kept grid stays the last one served
      position = integrated.position;
      grid_kept = applied ? got : want;
    }
  }
  EXPECT_GT(updated, 450);
  EXPECT_GT(refused, 40);
  EXPECT_GT(moves_applied, 10000);
  EXPECT_GT(runs_updated, 400);
}

// The cpu integration finds each integrated particle's cell for the next
// grid build (four at a time on SSE2): the cells hs_cell_index gives, for
// positions inside, on the edges of, and outside the grid, and NaN, and the
// survey of the occupied ones.
TEST(CpuIntegration, FindsTheCellsHsCellIndexFinds) {
  std::mt19937 rng(8);
  auto uniform = [&](float lo, float hi) { return lo + (hi - lo) * float(rng() >> 8) * (1.0f / 16777216.0f); };
  const hs_grid grid{-0.5f, -0.25f, 100.0f, 100, 50};  // 1 cm cells over [-0.5, 0.5] x [-0.25, 0.25]
  SmallState current;
  const float edges[] = {-0.5f, 0.5f, -0.25f, 0.25f, 0.0f, -0.0f, 0.4999999f, -0.5000001f, 1e30f, -1e30f};
  for (int k = 0; k < 4003; ++k) {  // not a multiple of four: the scalar tail runs too
    hs_float2 p{uniform(-0.6f, 0.6f), uniform(-0.3f, 0.3f)};
    if (k % 7 == 0) p.x = edges[std::size_t(k / 7) % 10];
    if (k % 11 == 0) p.y = edges[std::size_t(k / 11) % 10];
    if (k == 500) p.x = std::nanf("");
    current.position.push_back(p);
    current.velocity.push_back({0.0f, 0.0f});
    current.id.push_back(k);
  }
  PhysicsParams physics{};
  physics.small_inv_mass = 1.0f;
  physics.dt = 1e-5f;
  physics.small_radius = 1.0f;  // no particle moves that far: the codes stay OK
  current.angle.assign(current.position.size(), 0.0f);
  current.angular_velocity.assign(current.position.size(), 0.0f);
  Loads no_force;
  no_force.assign_zero(current.position.size());
  SmallState next;
  KnownCells cells;
  integrate_small_parallel(current, no_force, physics, next, &grid, &cells);
  CellSurvey expected;
  int outside = 0;
  for (std::size_t i = 0; i < next.position.size(); ++i) {
    const int c = hs_cell_index(grid, next.position[i]);
    ASSERT_EQ(cells.cell_of[i], c) << "particle " << i << " at " << next.position[i].x << ", " << next.position[i].y;
    expected.add(c);
    outside += c < 0;
  }
  EXPECT_EQ(cells.survey.lowest, expected.lowest);
  EXPECT_EQ(cells.survey.highest, expected.highest);
  EXPECT_GT(outside, 500);  // the test reached the outside and the edges
}

// The cpu integration runs four particles at a time: the same bits as one
// at a time, and the same failure, where a batch holds a non-finite force,
// a step longer than the radius or both, and for angles at the wrap. The
// same again where the loads hold the large particles' reactions already
// (LargeParallel::merge_into), with loads of -0 on particles spinning and
// moving along x at -0 under a gravity of -0 along x, which only the +0
// added in place of the external buffer keeps right.
TEST(CpuIntegration, FourAtATimeGivesTheBitsAndFailuresOfOneAtATime) {
  std::mt19937 rng(12);
  auto uniform = [&](float lo, float hi) { return lo + (hi - lo) * float(rng() >> 8) * (1.0f / 16777216.0f); };
  const std::size_t n = 1003;  // not a multiple of four: the tail runs too
  SmallState current;
  Loads load, external;
  load.assign_zero(n);
  external.assign_zero(n);
  const float wraps[] = {3.14159265358979f, -3.14159265358979f, 3.1415925f, -3.1415925f, 3.1415928f, -3.1415928f};
  for (std::size_t i = 0; i < n; ++i) {
    current.position.push_back({uniform(-1.0f, 1.0f), uniform(-1.0f, 1.0f)});
    current.velocity.push_back({uniform(-2.0f, 2.0f), uniform(-2.0f, 2.0f)});
    current.id.push_back(std::int32_t((i * 7919) % n));  // ids not in slot order
    current.angle.push_back(i % 5 == 0 ? wraps[i / 5 % 6] : uniform(-3.14f, 3.14f));
    current.angular_velocity.push_back(uniform(-50.0f, 50.0f));
    load.force[i] = {uniform(-3.0f, 3.0f), uniform(-3.0f, 3.0f)};
    load.torque[i] = uniform(-1e-4f, 1e-4f);
    if (i % 3 == 0) external.force[i] = {uniform(-1.0f, 1.0f), uniform(-1.0f, 1.0f)};
    if (i % 3 == 0) external.torque[i] = uniform(-1e-5f, 1e-5f);
    if (i % 3 == 1 && i % 2 == 0) {  // no reaction: the load alone, -0 from a sum of none
      load.force[i] = {-0.0f, -0.0f};
      load.torque[i] = -0.0f;
      current.angular_velocity[i] = -0.0f;
      current.velocity[i].x = -0.0f;  // with gravity's x of -0 below: the force's +0 shows too
    }
  }
  PhysicsParams physics{};
  physics.small_inv_mass = 12.7f;
  physics.small_inv_inertia = 5.1e5f;
  physics.dt = 2e-5f;
  physics.small_radius = 0.005f;
  physics.gravity = {-0.0f, -9.81f};
  // Four at a time with ordinary stores, and with the streaming stores of
  // a large state (SmallIntegration::kStreamFrom), which start at a chunk's
  // first particle on a 16-byte boundary.
  const auto both = [&](const char* what) {
    unsigned int four_failure = 0;
    Loads folded = load;  // what merge_into leaves: loads with a reaction hold it
    for (std::size_t i = 0; i < n; ++i) {
      if (i % 3 != 0 && external.force[i].x == 0.0f && external.force[i].y == 0.0f && external.torque[i] == 0.0f) continue;
      folded.force[i] = folded.force[i] + external.force[i];
      folded.torque[i] = folded.torque[i] + external.torque[i];
    }
    for (const auto& [stream, reactions_folded] : {std::pair{false, false}, {true, false}, {false, true}, {true, true}}) {
      SmallState four, one;
      size_like(current, four);
      size_like(current, one);
      SmallIntegration four_wide(current, reactions_folded ? folded : load, reactions_folded ? nullptr : &external,
                                 physics, four);
      four_wide.stream = stream;
      if (stream) {  // else run() falls back to ordinary stores
        for (const void* p : {static_cast<const void*>(four.velocity.data()), static_cast<const void*>(four.angle.data()),
                              static_cast<const void*>(four.angular_velocity.data()),
                              static_cast<const void*>(four.id.data())})
          EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % 16, 0u) << what;
      }
      // Streamed in two chunks, the second starting mid-line.
      four_failure = stream ? std::min(four_wide.run(0, 501), four_wide.run(501, n)) : four_wide.run(0, n);
      const unsigned int one_failure = SmallIntegration(current, load, &external, physics, one).run_one_at_a_time(0, n);
      EXPECT_EQ(four_failure, one_failure) << what << (stream ? ", streamed" : "") << (reactions_folded ? ", folded" : "");
      EXPECT_EQ(std::memcmp(four.position.data(), one.position.data(), n * sizeof(hs_float2)), 0) << what << stream;
      EXPECT_EQ(std::memcmp(four.velocity.data(), one.velocity.data(), n * sizeof(hs_float2)), 0) << what << stream;
      EXPECT_EQ(std::memcmp(four.angle.data(), one.angle.data(), n * sizeof(float)), 0) << what << stream;
      EXPECT_EQ(std::memcmp(four.angular_velocity.data(), one.angular_velocity.data(), n * sizeof(float)), 0)
          << what << stream;
      EXPECT_EQ(four.id, current.id) << what << stream;
    }
    return four_failure;
  };
  EXPECT_EQ(both("no failure"), HS_NO_FAILURE);
  load.force[601] = {std::nanf(""), 0.0f};                       // non-finite, id 601 * 7919 % n
  current.velocity[602] = {300.0f, 0.0f};                        // too fast, in the same batch
  external.torque[997] = std::numeric_limits<float>::infinity();  // the spin, in another batch
  current.velocity[1001] = {0.0f, -400.0f};                      // too fast, in the tail
  const unsigned int failure = both("failures");
  EXPECT_NE(failure, HS_NO_FAILURE);
  EXPECT_EQ(hs_failure_id(failure), std::min({601 * 7919 % 1003, 602 * 7919 % 1003, 997 * 7919 % 1003, 1001 * 7919 % 1003}));
}

TEST(Broadphase, FindsEveryTouchingPairAtRadiusRatio50WithoutAllPairs) {
  std::mt19937 rng(9);
  auto uniform = [&](float lo, float hi) { return lo + (hi - lo) * float(rng() >> 8) * (1.0f / 16777216.0f); };
  const std::size_t n = 5000;
  std::vector<float> radius(n);
  std::vector<hs_float2> position(n);
  for (std::size_t i = 0; i < n; ++i) {
    radius[i] = i % 100 == 0 ? 0.5f : uniform(0.01f, 0.05f);  // ratio 50 between extremes
    position[i] = {uniform(0.0f, 10.0f), uniform(0.0f, 10.0f)};
  }
  LargeBroadphase broadphase(radius);
  broadphase.build(position);
  std::vector<std::uint32_t> candidates;
  std::size_t total = 0, touching = 0;
  for (std::size_t i = 0; i < n; ++i) {
    broadphase.candidates(i, position, candidates);
    ASSERT_TRUE(std::is_sorted(candidates.begin(), candidates.end()));
    total += candidates.size();
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i || !hs_touching(position[j] - position[i], radius[i] + radius[j])) continue;
      ++touching;
      ASSERT_TRUE(std::binary_search(candidates.begin(), candidates.end(), std::uint32_t(j)))
          << "missed pair " << i << "-" << j;
    }
  }
  EXPECT_GT(touching, 0u);
  EXPECT_LT(total, n * n / 50) << "the broadphase is close to all-pairs";
}

// Near-linear: at 20,000 particles (radius ratio 50, the same density of
// particles) each query still returns a bounded handful of candidates.
TEST(Broadphase, CandidatesPerParticleStayBoundedAt20000) {
  std::mt19937 rng(10);
  auto uniform = [&](float lo, float hi) { return lo + (hi - lo) * float(rng() >> 8) * (1.0f / 16777216.0f); };
  for (std::size_t n : {5000u, 20000u}) {
    const float side = 10.0f * std::sqrt(float(n) / 5000.0f);
    std::vector<float> radius(n);
    std::vector<hs_float2> position(n);
    for (std::size_t i = 0; i < n; ++i) {
      radius[i] = i % 100 == 0 ? 0.5f : uniform(0.01f, 0.05f);
      position[i] = {uniform(0.0f, side), uniform(0.0f, side)};
    }
    LargeBroadphase broadphase(radius);
    broadphase.build(position);
    std::vector<std::uint32_t> candidates;
    std::size_t total = 0;
    for (std::size_t i = 0; i < n; ++i) {
      broadphase.candidates(i, position, candidates);
      total += candidates.size();
    }
    EXPECT_LT(double(total) / double(n), 30.0) << n << " particles";
  }
}

}  // namespace
}  // namespace hetsim

namespace hetsim {
namespace {

// The profile has one slot per phase in every mode; each mode fills the
// phases it runs (the device's from its events) and leaves the rest at 0.
TEST(Phases, EveryModeFillsThePhasesItRuns) {
  const Scene scene = test::random_scene(31, 2500, 60, true, 0.3f);
  const Phase computed[] = {Phase::grid_build, Phase::small_collision, Phase::large_small, Phase::integrate_small,
                            Phase::integrate_large};
  for (Mode mode : {Mode::reference, Mode::cpu, Mode::gpu, Mode::hetero}) {
    Simulation sim(scene, {mode, ""});
    test::run(sim, 3);
    const StepProfile& p = sim.last_profile();
    for (Phase phase : computed) {
      EXPECT_GT(p[phase], 0.0) << mode_name(mode) << ": " << name_of(phase);
    }
    EXPECT_GT(p[Phase::step], 0.0) << mode_name(mode);
    if (mode != Mode::gpu) {  // the gpu mode's one large-particle kernel counts as large-small
      EXPECT_GT(p[Phase::large_large], 0.0) << mode_name(mode);
    }
    const bool merged = mode == Mode::cpu || mode == Mode::gpu || mode == Mode::hetero;
    EXPECT_EQ(p[Phase::merge] > 0.0, merged) << mode_name(mode);
    EXPECT_EQ(p[Phase::sync_grid] > 0.0, mode == Mode::hetero) << mode_name(mode);
    EXPECT_EQ(p[Phase::sort], 0.0) << mode_name(mode) << ": no sorting asked for";
    for (Phase phase : {Phase::fluid_density, Phase::fluid_correction, Phase::fluid_viscosity, Phase::fluid_force}) {
      EXPECT_EQ(p[phase], 0.0) << mode_name(mode) << ": grains have no " << name_of(phase);
    }
    // Serial phases lie inside the step.
    if (mode == Mode::reference) {
      double sum = 0.0;
      for (std::size_t k = 1; k < kPhaseCount; ++k) sum += p.ms[k];
      EXPECT_LE(sum, p[Phase::step]);
    }
  }
}

// A fluid scene's step: the fluid's phases, its grid and prediction, and
// no granular collision.
TEST(Phases, TheFluidFillsItsPhasesInTheModesThatRunIt) {
  const Scene scene = load_scene(std::string(HETSIM_SOURCE_DIR) + "/scenes/dam_break.json");
  for (Mode mode : {Mode::reference, Mode::cpu}) {
    Simulation sim(scene, {mode, ""});
    test::run(sim, 3);
    const StepProfile& p = sim.last_profile();
    for (Phase phase : {Phase::grid_build, Phase::integrate_small, Phase::fluid_density, Phase::fluid_correction,
                        Phase::fluid_viscosity}) {
      EXPECT_GT(p[phase], 0.0) << mode_name(mode) << ": " << name_of(phase);
    }
    EXPECT_EQ(p[Phase::small_collision], 0.0) << mode_name(mode);
    EXPECT_EQ(p[Phase::large_small], 0.0) << mode_name(mode);
    if (mode == Mode::reference) {
      double sum = 0.0;
      for (std::size_t k = 1; k < kPhaseCount; ++k) sum += p.ms[k];
      EXPECT_LE(sum, p[Phase::step]);
    }
  }
}

TEST(Phases, SortingIsTimedWhereItRuns) {
  const Scene scene = test::random_scene(32, 2500, 20, true, 0.3f);
  for (Mode mode : {Mode::cpu, Mode::hetero}) {
    Simulation sim(scene, {mode, "", 0, true, SortMode::incremental});
    test::run(sim, 3);
    EXPECT_GT(sim.last_profile()[Phase::sort], 0.0) << mode_name(mode);
  }
}

TEST(Phases, EachHasOneIdAndOneLabel) {
  std::set<std::string> ids, labels;
  for (const auto& [phase, id] : EnumNames<Phase>::table) {
    ids.insert(id);
    labels.insert(phase_label(phase));
    EXPECT_EQ(parse_enum<Phase>(id), phase);
  }
  EXPECT_EQ(ids.size(), kPhaseCount);
  EXPECT_EQ(labels.size(), kPhaseCount);
}

// The control thread runs jobs in order: drain() returns once every job
// posted before it ran (the hetero step's guard when a pool phase throws).
TEST(ControlThread, DrainWaitsForEveryPostedJob) {
  ControlThread control;
  std::vector<int> ran;
  for (int k = 0; k < 5; ++k)
    (void)control.post([&ran, k] {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      ran.push_back(k);
    });
  control.drain();
  EXPECT_EQ(ran, (std::vector<int>{0, 1, 2, 3, 4}));
}

TEST(ControlThread, AJobsExceptionReachesItsFutureAndLaterJobsStillRun) {
  ControlThread control;
  bool later = false;
  auto failing = control.post([]() -> int { throw Error("job failed"); });
  (void)control.post([&] { later = true; });
  EXPECT_THROW(failing.get(), Error);
  control.drain();
  EXPECT_TRUE(later);
}

}  // namespace
}  // namespace hetsim
