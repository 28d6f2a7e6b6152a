#include "reference.h"

#include <algorithm>

namespace hetsim {

SmallState initial_small_state(const Scene& scene) {
  SmallState s;
  for (std::size_t i = 0; i < scene.small.size(); ++i) {
    const SmallParticle& p = scene.small[i];
    s.position.push_back({p.x, p.y});
    s.velocity.push_back({p.vx, p.vy});
    s.id.push_back(std::int32_t(i));
  }
  return s;
}

LargeState initial_large_state(const Scene& scene) {
  LargeState s;
  for (const LargeParticle& p : scene.large) {
    s.position.push_back({p.x, p.y});
    s.velocity.push_back({p.vx, p.vy});
    s.radius.push_back(p.radius);
  }
  return s;
}

void build_grid_reference(const hs_grid& grid, std::span<const hs_float2> position, CellGrid& out) {
  const std::size_t cells = std::size_t(grid.nx) * std::size_t(grid.ny);
  out.grid = grid;
  out.cell_of.assign(position.size(), -1);
  out.cell_count.assign(cells, 0u);
  out.cell_start.assign(cells, 0u);
  out.outside_count = 0;
  out.first_outside = -1;
  for (std::size_t i = 0; i < position.size(); ++i) {
    const int c = hs_cell_index(grid, position[i]);
    out.cell_of[i] = c;
    if (c < 0) {
      if (out.outside_count++ == 0) out.first_outside = int(i);
      continue;
    }
    ++out.cell_count[std::size_t(c)];
  }
  unsigned int running = 0;
  for (std::size_t c = 0; c < cells; ++c) {
    out.cell_start[c] = running;
    running += out.cell_count[c];
  }
  out.cell_particles.assign(running, 0u);
  std::vector<unsigned int> cursor = out.cell_start;
  for (std::size_t i = 0; i < position.size(); ++i) {
    if (out.cell_of[i] >= 0) out.cell_particles[cursor[std::size_t(out.cell_of[i])]++] = unsigned(i);
  }
}

void small_forces_reference(const SmallState& small, const CellGrid& grid,
                            std::span<const hs_wall> walls, const hs_small_params& params,
                            std::vector<hs_float2>& force) {
  force.resize(small.position.size());
  for (int i = 0; i < params.count; ++i) {
    force[std::size_t(i)] = hs_small_force(i, small.position.data(), small.velocity.data(),
                                           grid.cell_of.data(), grid.cell_start.data(),
                                           grid.cell_count.data(), grid.cell_particles.data(),
                                           walls.data(), params);
  }
}

void large_forces_reference(const LargeState& large, const SmallState& small, const CellGrid& grid,
                            std::span<const hs_wall> walls, const PhysicsParams& physics,
                            std::vector<hs_float2>& large_force,
                            std::vector<hs_float2>& small_external_force) {
  const std::size_t n = large.position.size();
  large_force.assign(n, hs_float2{0.0f, 0.0f});
  std::fill(small_external_force.begin(), small_external_force.end(), hs_float2{0.0f, 0.0f});
  const float k = physics.stiffness, mu = physics.friction;

  for (std::size_t i = 0; i < n; ++i) {
    const hs_float2 xi = large.position[i], vi = large.velocity[i];
    const float ri = large.radius[i];
    hs_float2 f{0.0f, 0.0f};
    // Large-large: every other large particle, in index order.
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      const float c = hs_pair_damping(physics.two_zeta_sqrt_k, physics.damping_offset,
                                      physics.large_inv_mass[i], physics.large_inv_mass[j]);
      f += hs_contact_force(large.position[j] - xi, large.velocity[j] - vi, ri + large.radius[j], k,
                            c, mu, physics.inv_dt);
    }
    for (const hs_wall& w : walls) {
      f += hs_wall_force(w, xi, vi, ri, k, physics.damping_large_wall[i], mu, physics.inv_dt);
    }
    // Large-small: the small-grid cells under the bounding box of the reach.
    if (!small.position.empty()) {
      const hs_grid& g = grid.grid;
      const float reach = ri + physics.small_radius;
      // Clamped in float first: a far-away particle must not overflow the int.
      auto cell_range = [](float lo, float hi, float origin, float inv, int cells, int& a, int& b) {
        auto cell = [&](float v) {
          return int(std::clamp(hs_floor((v - origin) * inv), -1.0f, float(cells)));
        };
        a = std::max(0, cell(lo));
        b = std::min(cells - 1, cell(hi));
      };
      int x0, x1, y0, y1;
      cell_range(xi.x - reach, xi.x + reach, g.origin_x, g.inv_cell_size, g.nx, x0, x1);
      cell_range(xi.y - reach, xi.y + reach, g.origin_y, g.inv_cell_size, g.ny, y0, y1);
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          const std::size_t c = std::size_t(y) * std::size_t(g.nx) + std::size_t(x);
          const unsigned int begin = grid.cell_start[c], end = begin + grid.cell_count[c];
          for (unsigned int s = begin; s < end; ++s) {
            const unsigned int j = grid.cell_particles[s];
            const hs_float2 fs =
                hs_contact_force(small.position[j] - xi, small.velocity[j] - vi, reach, k,
                                 physics.damping_large_small[i], mu, physics.inv_dt);
            f += fs;
            small_external_force[j] -= fs;
          }
        }
      }
    }
    large_force[i] = f;
  }
}

}  // namespace hetsim
