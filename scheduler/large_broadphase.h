// Broadphase for large particles of widely varying radii: a hierarchy of
// hashed uniform grids, one level per factor of two in radius, each with
// cells two level-radii wide. A query looks into every level's cells under
// the particle's reach, so the cost stays near-linear in the particle count
// for radius ratios of 50 and more (no all-pairs).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "cl/hetsim_shared.h"

namespace hetsim {

class LargeBroadphase {
 public:
  // Radii are fixed for a run; the levels are laid out once from them.
  explicit LargeBroadphase(std::span<const float> radius);

  // Bins the particles by their current positions.
  void build(std::span<const hs_float2> position);

  // Every particle j != i that may touch i, ascending, without duplicates
  // (a superset of the touching ones); with a margin, every j that may come
  // within `margin` of touching i.
  void candidates(std::size_t i, std::span<const hs_float2> position, std::vector<std::uint32_t>& out,
                  float margin = 0.0f) const;

 private:
  struct Level {
    float max_radius = 0.0f;
    float cell_size = 0.0f;
    std::vector<std::uint32_t> members;      // particle indices of this level
    std::uint32_t table_mask = 0;            // table size - 1 (a power of two)
    std::vector<std::uint32_t> bucket_start; // table size + 1
    std::vector<std::uint32_t> bucket_items; // particle indices, grouped by bucket
  };
  std::uint32_t bucket_of(const Level& level, std::int64_t cx, std::int64_t cy) const;
  std::int64_t cell_coord(const Level& level, float v) const;

  std::vector<float> radius_;
  std::vector<Level> levels_;
};

}  // namespace hetsim
