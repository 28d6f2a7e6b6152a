// The block transition sort against std::sort, and Z-order keys.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "scheduler/zorder_sort.h"

namespace hetsim {
namespace {

std::vector<std::uint64_t> random_keys(std::size_t n, std::uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<std::uint64_t> keys(n);
  for (std::size_t i = 0; i < n; ++i) keys[i] = (rng() & 0xffffffff00000000ull) | std::uint32_t(i);  // unique
  return keys;
}

void expect_sorts_like_std_sort(std::vector<std::uint64_t> keys, const char* what) {
  std::vector<std::uint64_t> expected = keys;
  std::sort(expected.begin(), expected.end());
  const SortStats stats = BlockTransitionSort().sort(keys, 1 << 20);
  EXPECT_TRUE(stats.sorted) << what;
  EXPECT_EQ(keys, expected) << what;
}

TEST(BlockTransitionSort, MatchesStdSortOnRandomNearlySortedAndAdversarialInputs) {
  for (std::size_t n : {0u, 1u, 1000u, 1024u, 1025u, 50000u}) {
    expect_sorts_like_std_sort(random_keys(n, 1), "random");
    std::vector<std::uint64_t> nearly = random_keys(n, 2);
    std::sort(nearly.begin(), nearly.end());
    std::mt19937 rng(3);
    for (std::size_t k = 0; k + 1 < n && k < n / 20; ++k) {  // 5% local swaps
      const std::size_t i = rng() % (n - 1);
      std::swap(nearly[i], nearly[i + std::min<std::size_t>(n - 1 - i, 1 + rng() % 8)]);
    }
    expect_sorts_like_std_sort(nearly, "nearly sorted");
    std::vector<std::uint64_t> reversed = random_keys(n, 4);
    std::sort(reversed.rbegin(), reversed.rend());  // the worst case: every block travels
    expect_sorts_like_std_sort(reversed, "reversed");
  }
}

TEST(RadixSort, MatchesStdSort) {
  for (std::size_t n : {0u, 1u, 1000u, 50000u}) {
    std::vector<std::uint64_t> keys = random_keys(n, 8), scratch;
    std::vector<std::uint64_t> expected = keys;
    std::sort(expected.begin(), expected.end());
    radix_sort_parallel(keys, scratch);
    EXPECT_EQ(keys, expected) << n;
  }
}

TEST(BlockTransitionSort, NearlySortedDataConvergesInAFewPasses) {
  std::vector<std::uint64_t> keys = random_keys(50000, 5);
  std::sort(keys.begin(), keys.end());
  // Particles that moved one block's worth at most.
  std::mt19937 rng(6);
  for (int k = 0; k < 500; ++k) {
    const std::size_t i = rng() % (keys.size() - 600);
    std::swap(keys[i], keys[i + 1 + rng() % 500]);
  }
  const SortStats stats = BlockTransitionSort().sort(keys, 64);
  EXPECT_TRUE(stats.sorted);
  EXPECT_LE(stats.passes, 4);
  EXPECT_TRUE(std::is_sorted(keys.begin(), keys.end()));
}

TEST(BlockTransitionSort, ABoundedRunLeavesEveryKeyWithinItsBound) {
  // With P passes a key moves at most P blocks, and the blocks are sorted.
  std::vector<std::uint64_t> keys = random_keys(20000, 7);
  std::reverse(keys.begin(), keys.end());
  const SortStats stats = BlockTransitionSort().sort(keys, 2);
  EXPECT_EQ(stats.passes, 2);
  EXPECT_FALSE(stats.sorted);
  const std::size_t block = BlockTransitionSort::kBlock;
  for (std::size_t b = 0; b * block < keys.size(); ++b) {
    const auto first = keys.begin() + std::ptrdiff_t(b * block);
    const auto last = keys.begin() + std::ptrdiff_t(std::min(keys.size(), (b + 1) * block));
    EXPECT_TRUE(std::is_sorted(first, last)) << "block " << b;
  }
}

TEST(Morton, InterleavesBitsAndOrdersCellsAlongTheZCurve) {
  EXPECT_EQ(morton_key(0, 0), 0u);
  EXPECT_EQ(morton_key(1, 0), 1u);
  EXPECT_EQ(morton_key(0, 1), 2u);
  EXPECT_EQ(morton_key(1, 1), 3u);
  EXPECT_EQ(morton_key(2, 0), 4u);
  EXPECT_EQ(morton_key(0xffff, 0xffff), 0xffffffffu);
  hs_grid grid{};
  grid.inv_cell_size = 1.0f;
  grid.nx = grid.ny = 100;
  EXPECT_LT(zorder_key(grid, {0.5f, 0.5f}, 7), zorder_key(grid, {1.5f, 0.5f}, 3));
  EXPECT_EQ(zorder_key(grid, {0.5f, 0.5f}, 7) & 0xffffffffu, 7u);
  EXPECT_GT(zorder_key(grid, {-5.0f, 0.5f}, 0), zorder_key(grid, {99.5f, 99.5f}, 0));  // outside sorts last
}

}  // namespace
}  // namespace hetsim

#include <numeric>

#include "host/reference.h"
#include "hetsim/simulation.h"
#include "tests/test_support.h"

namespace hetsim {
namespace {

struct SortCase {
  Mode mode;
  bool shared;
  SortMode sort;
};

class WithSorting : public ::testing::TestWithParam<SortCase> {};

// Sorting moves particles between slots but never changes a result: cells
// hold their particles in id order and every sum runs in id or large-index
// order, so the sorted run matches the unsorted reference bit for bit. After
// every step the slots hold a permutation of the ids.
TEST_P(WithSorting, KeepsEveryParticleAndMatchesTheReferenceBitForBit) {
  const SortCase c = GetParam();
  Scene scene = test::random_scene(41, 3000, 60, true, 0.2f);
  // Start from a scrambled layout, so the first sorts have work to do.
  std::mt19937 rng(42);
  std::shuffle(scene.small.begin(), scene.small.end(), rng);
  Simulation sorted(scene, {c.mode, "", 0, c.shared, c.sort});
  Simulation reference(scene, {Mode::reference, ""});
  bool moved = false;
  for (int step = 0; step < 120; ++step) {
    sorted.step();
    reference.step();
    std::vector<std::int32_t> ids = sorted.small_slot_ids();
    std::vector<std::int32_t> identity(ids.size());
    std::iota(identity.begin(), identity.end(), 0);
    moved = moved || ids != identity;
    std::sort(ids.begin(), ids.end());
    ASSERT_EQ(ids, identity) << "not a permutation after step " << step;
    if (step % 20 == 19) {
      ASSERT_EQ(test::first_difference(sorted.particles(), reference.particles()), "") << "step " << step;
    }
  }
  EXPECT_TRUE(moved) << "the sort never reordered anything";
}

INSTANTIATE_TEST_SUITE_P(Modes, WithSorting,
                         ::testing::Values(SortCase{Mode::cpu, true, SortMode::incremental},
                                           SortCase{Mode::cpu, true, SortMode::full},
                                           SortCase{Mode::hetero, true, SortMode::incremental},
                                           SortCase{Mode::hetero, false, SortMode::incremental},
                                           SortCase{Mode::hetero, true, SortMode::full}),
                         [](const auto& test_info) {
                           const SortCase& c = test_info.param;
                           return std::string(mode_name(c.mode)) + (c.mode == Mode::hetero ? (c.shared ? "_shared" : "_copy") : "") +
                                  "_" + sort_mode_name(c.sort);
                         });

// The order found: a permutation whose keys are sorted (full, or incremental
// once converged) or, for a bounded incremental run, sorted within blocks.
TEST(SmallReorder, FindsAValidZOrder) {
  const Scene scene = test::random_scene(43, 20000, 0, false);
  const hs_grid grid = make_small_grid(scene);
  SmallState state = initial_small_state(scene);
  std::mt19937 rng(44);
  std::vector<std::uint32_t> scramble(state.position.size());
  std::iota(scramble.begin(), scramble.end(), 0u);
  std::shuffle(scramble.begin(), scramble.end(), rng);
  std::vector<hs_float2> scratch;
  std::vector<std::int32_t> scratch_ids;
  apply_order<hs_float2>(scramble, state.position, scratch);
  apply_order<std::int32_t>(scramble, state.id, scratch_ids);
  for (SortMode mode : {SortMode::full, SortMode::incremental}) {
    SmallReorder reorder(mode);
    SmallState s = state;
    for (int round = 0; round < 8; ++round) {  // incremental: converges over steps
      std::vector<std::uint32_t> order;
      const SortStats stats = reorder.find_order(grid, s.position, s.id, order);
      std::vector<std::uint32_t> check = order;
      std::sort(check.begin(), check.end());
      for (std::size_t k = 0; k < check.size(); ++k) ASSERT_EQ(check[k], k);
      apply_order<hs_float2>(order, s.position, scratch);
      apply_order<std::int32_t>(order, s.id, scratch_ids);
      std::vector<std::uint64_t> keys(s.position.size());
      for (std::size_t k = 0; k < keys.size(); ++k) keys[k] = zorder_key(grid, s.position[k], s.id[k]);
      if (stats.sorted) {
        EXPECT_TRUE(std::is_sorted(keys.begin(), keys.end())) << sort_mode_name(mode);
        break;
      }
      for (std::size_t b = 0; b * BlockTransitionSort::kBlock < keys.size(); ++b) {
        const auto first = keys.begin() + std::ptrdiff_t(b * BlockTransitionSort::kBlock);
        const auto last = keys.begin() + std::ptrdiff_t(std::min(keys.size(), (b + 1) * BlockTransitionSort::kBlock));
        ASSERT_TRUE(std::is_sorted(first, last));
      }
      ASSERT_LT(round, 7) << "incremental sorting did not converge in 8 rounds";
    }
  }
}

TEST(SmallReorder, SortingOutsideTheCpuModesIsRefused) {
  const Scene scene = test::random_scene(45, 100, 0);
  EXPECT_THROW(Simulation(scene, {Mode::gpu, "", 0, true, SortMode::incremental}), Error);
  EXPECT_THROW(Simulation(scene, {Mode::reference, "", 0, true, SortMode::full}), Error);
}

}  // namespace
}  // namespace hetsim
