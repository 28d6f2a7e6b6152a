#include "scheduler/large_broadphase.h"

#include <algorithm>
#include <cmath>

namespace hetsim {

LargeBroadphase::LargeBroadphase(std::span<const float> radius) : radius_(radius.begin(), radius.end()) {
  if (radius_.empty()) return;
  const float r_min = *std::min_element(radius_.begin(), radius_.end());
  const float r_max = *std::max_element(radius_.begin(), radius_.end());
  // Level l holds radii in (r_min 2^(l-1), r_min 2^l]; level 0 holds r_min.
  const int count = 1 + std::max(0, int(std::ceil(std::log2(double(r_max) / double(r_min)))));
  levels_.resize(std::size_t(count));
  for (std::size_t i = 0; i < radius_.size(); ++i) {
    int l = int(std::ceil(std::log2(double(radius_[i]) / double(r_min))));
    l = std::clamp(l, 0, count - 1);
    Level& level = levels_[std::size_t(l)];
    level.members.push_back(std::uint32_t(i));
    level.max_radius = std::max(level.max_radius, radius_[i]);
  }
  for (Level& level : levels_) {
    level.cell_size = 2.0f * level.max_radius;
    std::uint32_t size = 1;
    while (size < 2 * level.members.size()) size <<= 1;
    level.table_mask = size - 1;
    level.bucket_start.assign(std::size_t(size) + 1, 0u);
    level.bucket_items.resize(level.members.size());
  }
}

std::int64_t LargeBroadphase::cell_coord(const Level& level, float v) const {
  // Clamped so that far-away (even non-finite) positions stay in range.
  const double c = std::floor(double(v) / double(level.cell_size));
  return std::int64_t(std::clamp(std::isnan(c) ? 0.0 : c, -1e9, 1e9));
}

std::uint32_t LargeBroadphase::bucket_of(const Level& level, std::int64_t cx, std::int64_t cy) const {
  const std::uint64_t h = std::uint64_t(cx) * 0x9E3779B97F4A7C15ull ^ std::uint64_t(cy) * 0xC2B2AE3D27D4EB4Full;
  return std::uint32_t((h ^ (h >> 29)) & level.table_mask);
}

void LargeBroadphase::build(std::span<const hs_float2> position) {
  for (Level& level : levels_) {
    if (level.members.empty()) continue;
    std::fill(level.bucket_start.begin(), level.bucket_start.end(), 0u);
    std::vector<std::uint32_t> bucket(level.members.size());
    for (std::size_t m = 0; m < level.members.size(); ++m) {
      const hs_float2 p = position[level.members[m]];
      bucket[m] = bucket_of(level, cell_coord(level, p.x), cell_coord(level, p.y));
      ++level.bucket_start[bucket[m] + 1];
    }
    for (std::size_t b = 1; b < level.bucket_start.size(); ++b) level.bucket_start[b] += level.bucket_start[b - 1];
    std::vector<std::uint32_t> cursor(level.bucket_start.begin(), level.bucket_start.end() - 1);
    for (std::size_t m = 0; m < level.members.size(); ++m) level.bucket_items[cursor[bucket[m]]++] = level.members[m];
  }
}

void LargeBroadphase::candidates(std::size_t i, std::span<const hs_float2> position,
                                 std::vector<std::uint32_t>& out, float margin) const {
  out.clear();
  const hs_float2 p = position[i];
  for (const Level& level : levels_) {
    if (level.members.empty()) continue;
    const float reach = radius_[i] + level.max_radius + margin;
    const std::int64_t x0 = cell_coord(level, p.x - reach), x1 = cell_coord(level, p.x + reach);
    const std::int64_t y0 = cell_coord(level, p.y - reach), y1 = cell_coord(level, p.y + reach);
    const double cells = double(x1 - x0 + 1) * double(y1 - y0 + 1);
    if (cells >= double(level.members.size())) {
      // Cheaper to take the whole level than to visit its cells.
      out.insert(out.end(), level.members.begin(), level.members.end());
      continue;
    }
    for (std::int64_t cy = y0; cy <= y1; ++cy) {
      for (std::int64_t cx = x0; cx <= x1; ++cx) {
        const std::uint32_t b = bucket_of(level, cx, cy);
        out.insert(out.end(), level.bucket_items.begin() + level.bucket_start[b],
                   level.bucket_items.begin() + level.bucket_start[b + 1]);
      }
    }
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  out.erase(std::remove(out.begin(), out.end(), std::uint32_t(i)), out.end());
}

}  // namespace hetsim
