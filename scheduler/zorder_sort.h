// Incremental Z-order sorting of small particles (Harada, section 2.2): keys
// are Morton codes of the particles' grid cells, sorted by a block
// transition sort (Harada, Game Physics Pearls 2010, ch. 7): an odd-even
// transition sort whose elements are blocks; each pass merges pairs of
// neighbouring blocks, even and odd pairs alternating. Data that was sorted
// last step is nearly sorted now, so a few passes restore the order.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "hetsim_shared.h"

namespace hetsim {

// Interleaves the low 16 bits of x and y (x in the even bits).
std::uint32_t morton_key(std::uint32_t x, std::uint32_t y);

// Morton code of the particle's cell (outside the grid: after every cell),
// then its id: unique keys, so the sorted order is unique.
std::uint64_t zorder_key(const hs_grid& grid, hs_float2 position, std::int32_t id);

struct SortStats {
  int passes = 0;       // transition passes run
  bool sorted = false;  // the keys ended fully sorted
};

// Sorts keys in place. Blocks of kBlock keys are sorted first, then
// transition passes merge neighbouring blocks until an even and an odd pass
// in a row exchange nothing (sorted), or max_passes ran. Each pass runs its
// block pairs in parallel.
class BlockTransitionSort {
 public:
  static constexpr std::size_t kBlock = 1024;
  SortStats sort(std::span<std::uint64_t> keys, int max_passes) const;
};

}  // namespace hetsim
