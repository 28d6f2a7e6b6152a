// The block transition sort against std::sort, and Z-order keys.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "zorder_sort.h"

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
