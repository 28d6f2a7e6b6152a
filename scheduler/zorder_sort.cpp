#include "zorder_sort.h"

#include <algorithm>
#include <atomic>

#include "parallel.h"

namespace hetsim {

std::uint32_t morton_key(std::uint32_t x, std::uint32_t y) {
  auto spread = [](std::uint32_t v) {
    v &= 0xffffu;
    v = (v | (v << 8)) & 0x00ff00ffu;
    v = (v | (v << 4)) & 0x0f0f0f0fu;
    v = (v | (v << 2)) & 0x33333333u;
    v = (v | (v << 1)) & 0x55555555u;
    return v;
  };
  return spread(x) | (spread(y) << 1);
}

std::uint64_t zorder_key(const hs_grid& grid, hs_float2 position, std::int32_t id) {
  const int cx = hs_cell_coord(position.x, grid.origin_x, grid.inv_cell_size, grid.nx);
  const int cy = hs_cell_coord(position.y, grid.origin_y, grid.inv_cell_size, grid.ny);
  const std::uint64_t cell = (cx < 0 || cy < 0) ? 0xffffffffull : morton_key(std::uint32_t(cx), std::uint32_t(cy));
  return (cell << 32) | std::uint32_t(id);
}

const char* sort_mode_name(SortMode mode) {
  switch (mode) {
    case SortMode::off: return "off";
    case SortMode::incremental: return "incremental";
    case SortMode::full: return "full";
  }
  return "?";
}

SortStats SmallReorder::find_order(const hs_grid& grid, std::span<const hs_float2> position,
                                   std::span<const std::int32_t> id, std::vector<std::uint32_t>& new_order) {
  const std::size_t n = position.size();
  keys_.resize(n);
  slot_of_id_.resize(n);
  parallel::for_range(0, n, 4096, [&](std::size_t lo, std::size_t hi) {
    for (std::size_t s = lo; s != hi; ++s) {
      keys_[s] = zorder_key(grid, position[s], id[s]);
      slot_of_id_[std::size_t(id[s])] = std::uint32_t(s);
    }
  });
  SortStats stats;
  if (mode_ == SortMode::full) {
    std::sort(keys_.begin(), keys_.end());
    stats.sorted = true;
  } else {
    stats = BlockTransitionSort().sort(keys_, kMaxPasses);
  }
  new_order.resize(n);
  parallel::for_range(0, n, 4096, [&](std::size_t lo, std::size_t hi) {
    for (std::size_t k = lo; k != hi; ++k) new_order[k] = slot_of_id_[keys_[k] & 0xffffffffu];
  });
  return stats;
}

SortStats BlockTransitionSort::sort(std::span<std::uint64_t> keys, int max_passes) const {
  SortStats stats;
  const std::size_t n = keys.size();
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  auto block_begin = [&](std::size_t b) { return keys.begin() + std::ptrdiff_t(std::min(n, b * kBlock)); };
  // Each block on its own (nearly sorted input: insertion sort is linear).
  parallel::for_range(0, blocks, 1, [&](std::size_t lo, std::size_t hi) {
    for (std::size_t b = lo; b != hi; ++b) {
      auto first = block_begin(b), last = block_begin(b + 1);
      for (auto it = first + (first == last ? 0 : 1); it < last; ++it) {
        const std::uint64_t key = *it;
        auto hole = it;
        for (; hole > first && *(hole - 1) > key; --hole) *hole = *(hole - 1);
        *hole = key;
      }
    }
  });
  if (blocks < 2) {
    stats.sorted = true;
    return stats;
  }
  int quiet_passes = 0;  // consecutive passes without an exchange
  for (int pass = 0; pass < max_passes; ++pass) {
    const std::size_t parity = std::size_t(pass % 2);
    const std::size_t pairs = (blocks - parity) / 2;
    const std::size_t exchanged = parallel::reduce(
        0, pairs, 1, std::size_t(0),
        [&](std::size_t lo, std::size_t hi, std::size_t count) {
          for (std::size_t p = lo; p != hi; ++p) {
            const std::size_t left = parity + 2 * p;
            auto first = block_begin(left), middle = block_begin(left + 1), last = block_begin(left + 2);
            if (middle == last || *(middle - 1) <= *middle) continue;  // already in order
            std::inplace_merge(first, middle, last);
            ++count;
          }
          return count;
        },
        [](std::size_t a, std::size_t b) { return a + b; });
    ++stats.passes;
    quiet_passes = exchanged == 0 ? quiet_passes + 1 : 0;
    if (quiet_passes >= 2) break;  // every block boundary is in order
  }
  stats.sorted = std::is_sorted(keys.begin(), keys.end());
  return stats;
}

}  // namespace hetsim
