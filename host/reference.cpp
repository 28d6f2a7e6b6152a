#include "host/reference.h"

#include <algorithm>

#include "cl/gather.h"
#include "cl/grid.h"
#include "host/large_contact.h"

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

void build_grid_reference(const hs_grid& grid, std::span<const hs_float2> position, std::span<const std::int32_t> id,
                          CellGrid& out) {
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
      ++out.outside_count;
      if (out.first_outside < 0 || id[i] < out.first_outside) out.first_outside = id[i];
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
  sort_cells_by_id(id, out);
}

void sort_cells_by_id(std::span<const std::int32_t> id, CellGrid& grid) {
  for (std::size_t c = 0; c < grid.cell_count.size(); ++c) {
    if (grid.cell_count[c] < 2) continue;
    unsigned int* first = grid.cell_particles.data() + grid.cell_start[c];
    std::sort(first, first + grid.cell_count[c], [&](unsigned int a, unsigned int b) { return id[a] < id[b]; });
  }
}

void small_forces_reference(const SmallState& small, const CellGrid& grid,
                            std::span<const hs_wall> walls, const BodyContacts& bodies,
                            const hs_small_params& params, std::vector<hs_float2>& force) {
  force.resize(small.position.size());
  for (int i = 0; i < params.count; ++i) {
    force[std::size_t(i)] = hs_small_force(i, small.position.data(), small.velocity.data(),
                                           grid.cell_of.data(), grid.cell_start.data(),
                                           grid.cell_count.data(), grid.cell_particles.data(),
                                           walls.data(), params);
  }
  for (const hs_cell_run& run : bodies.runs) add_body_forces_in_run(small, grid, bodies, params, run, force);
}

void add_body_forces_in_run(const SmallState& small, const CellGrid& grid, const BodyContacts& bodies,
                            const hs_small_params& params, const hs_cell_run& run, std::vector<hs_float2>& force) {
  const std::size_t row = std::size_t(run.row) * std::size_t(grid.grid.nx);
  const unsigned int begin = grid.cell_start[row + std::size_t(run.first)];
  const unsigned int end = grid.cell_start[row + std::size_t(run.last)] + grid.cell_count[row + std::size_t(run.last)];
  for (unsigned int s = begin; s < end; ++s) {
    const unsigned int j = grid.cell_particles[s];
    force[j] = bodies.add(force[j], small.position[j], small.velocity[j], params.radius, params.inv_mass);
  }
}

void large_forces_without_small_reference(const LargeState& large, std::span<const hs_wall> walls,
                                          const BodyContacts& bodies, const PhysicsParams& physics,
                                          std::vector<hs_float2>& large_force) {
  const std::size_t n = large.position.size();
  large_force.resize(n);
  // The reference considers every other large particle (no broadphase).
  std::vector<std::size_t> everyone(n);
  for (std::size_t j = 0; j < n; ++j) everyone[j] = j;
  for (std::size_t i = 0; i < n; ++i) large_force[i] = large_force_without_small(i, large, everyone, walls, bodies, physics);
}

void add_large_small_forces_reference(const LargeState& large, const SmallState& small, const CellGrid& grid,
                                      const PhysicsParams& physics, std::vector<hs_float2>& large_force,
                                      std::vector<hs_float2>& small_external_force) {
  std::fill(small_external_force.begin(), small_external_force.end(), hs_float2{0.0f, 0.0f});
  const SmallGridView view = view_of(small, grid);
  for (std::size_t i = 0; i < large.position.size(); ++i) {
    large_force[i] = add_large_small_forces(i, large_force[i], large, view, physics,
                                            [&](unsigned int j, hs_float2 fs) { small_external_force[j] -= fs; });
  }
}

}  // namespace hetsim
