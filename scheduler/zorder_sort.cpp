#include "scheduler/zorder_sort.h"

#include <algorithm>
#include <array>

#include "scheduler/parallel.h"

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

void radix_sort_parallel(std::vector<std::uint64_t>& keys, std::vector<std::uint64_t>& scratch) {
  constexpr std::size_t kChunks = 16;  // fixed, so the scatter order never depends on threads
  const std::size_t n = keys.size();
  scratch.resize(n);
  const std::size_t chunk = (n + kChunks - 1) / kChunks;
  std::vector<std::array<std::size_t, 256>> histogram(kChunks);
  for (int pass = 0; pass < 8; ++pass) {
    const int shift = 8 * pass;
    parallel::for_range(0, kChunks, 1, [&](std::size_t lo, std::size_t hi) {
      for (std::size_t c = lo; c != hi; ++c) {
        histogram[c].fill(0);
        for (std::size_t i = c * chunk; i < std::min(n, (c + 1) * chunk); ++i) ++histogram[c][(keys[i] >> shift) & 0xff];
      }
    });
    // Offsets: digit-major, chunk-minor, so the scatter is stable.
    std::size_t running = 0, largest = 0;
    for (std::size_t d = 0; d < 256; ++d) {
      std::size_t digit_total = 0;
      for (std::size_t c = 0; c < kChunks; ++c) {
        const std::size_t count = histogram[c][d];
        histogram[c][d] = running;
        running += count;
        digit_total += count;
      }
      largest = std::max(largest, digit_total);
    }
    if (largest == n) continue;  // every key has the same digit: nothing moves
    parallel::for_range(0, kChunks, 1, [&](std::size_t lo, std::size_t hi) {
      for (std::size_t c = lo; c != hi; ++c) {
        std::array<std::size_t, 256>& offset = histogram[c];
        for (std::size_t i = c * chunk; i < std::min(n, (c + 1) * chunk); ++i)
          scratch[offset[(keys[i] >> shift) & 0xff]++] = keys[i];
      }
    });
    keys.swap(scratch);
  }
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
  // Each block on its own (nearly sorted input: insertion sort is linear,
  // and a key already after its predecessor costs one comparison).
  parallel::for_range(0, blocks, 8, [&](std::size_t lo, std::size_t hi) {
    for (std::size_t b = lo; b != hi; ++b) {
      std::uint64_t* first = keys.data() + std::min(n, b * kBlock);
      std::uint64_t* last = keys.data() + std::min(n, (b + 1) * kBlock);
      for (std::uint64_t* it = first + 1; it < last; ++it) {
        if (*(it - 1) <= *it) continue;
        const std::uint64_t key = *it;
        std::uint64_t* hole = it;
        for (; hole > first && *(hole - 1) > key; --hole) *hole = *(hole - 1);
        *hole = key;
      }
    }
  });
  if (blocks < 2) {
    stats.sorted = true;
    return stats;
  }
  // Sorted blocks with every boundary in order are sorted as a whole.
  auto boundaries_in_order = [&] {
    for (std::size_t b = 1; b < blocks; ++b)
      if (*(block_begin(b) - 1) > *block_begin(b)) return false;
    return true;
  };
  for (int pass = 0; pass < max_passes && !boundaries_in_order(); ++pass) {
    const std::size_t parity = std::size_t(pass % 2);
    const std::size_t pairs = (blocks - parity) / 2;
    parallel::for_range(0, pairs, 8, [&](std::size_t lo, std::size_t hi) {
      for (std::size_t p = lo; p != hi; ++p) {
        const std::size_t left = parity + 2 * p;
        auto first = block_begin(left), middle = block_begin(left + 1), last = block_begin(left + 2);
        if (middle == last || *(middle - 1) <= *middle) continue;  // already in order
        // Only the left block's keys above the right's first and the right
        // block's keys below the left's last change places.
        std::inplace_merge(std::upper_bound(first, middle, *middle), middle,
                           std::lower_bound(middle, last, *(middle - 1)));
      }
    });
    ++stats.passes;
  }
  stats.sorted = boundaries_in_order();  // the blocks are sorted: no need to scan every key
  return stats;
}

}  // namespace hetsim
