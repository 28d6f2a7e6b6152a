#include "small_parallel.h"

#include "parallel.h"
#include "reference.h"
#include "reference.h"
#include "step_common.h"

namespace hetsim {
namespace {
constexpr std::size_t kGrain = 1024;  // particles per task
}

void build_grid_parallel(const hs_grid& grid, std::span<const hs_float2> position, std::span<const std::int32_t> id,
                         CellGrid& out) {
  const std::size_t cells = std::size_t(grid.nx) * std::size_t(grid.ny);
  out.grid = grid;
  out.cell_of.resize(position.size());
  parallel::for_range(0, position.size(), kGrain, [&](std::size_t lo, std::size_t hi) {
    for (std::size_t i = lo; i != hi; ++i) out.cell_of[i] = hs_cell_index(grid, position[i]);
  }, "grid cells");
  out.cell_count.assign(cells, 0u);
  out.outside_count = 0;
  out.first_outside = -1;
  for (std::size_t i = 0; i < position.size(); ++i) {
    const int c = out.cell_of[i];
    if (c >= 0) {
      ++out.cell_count[std::size_t(c)];
    } else {
      ++out.outside_count;
      if (out.first_outside < 0 || id[i] < out.first_outside) out.first_outside = id[i];
    }
  }
  out.cell_start.resize(cells);
  unsigned int running = 0;
  for (std::size_t c = 0; c < cells; ++c) {
    out.cell_start[c] = running;
    running += out.cell_count[c];
  }
  out.cell_particles.resize(running);
  std::vector<unsigned int>& cursor = out.cell_cursor;
  cursor = out.cell_start;
  for (std::size_t i = 0; i < position.size(); ++i)
    if (out.cell_of[i] >= 0) out.cell_particles[cursor[std::size_t(out.cell_of[i])]++] = unsigned(i);
  sort_cells_by_id(id, out);
}

void small_forces_parallel(const SmallState& small, const CellGrid& grid, std::span<const hs_wall> walls,
                           const BodyContacts& bodies, const hs_small_params& params, std::vector<hs_float2>& force) {
  force.resize(small.position.size());
  parallel::for_range(0, small.position.size(), kGrain, [&](std::size_t lo, std::size_t hi) {
    for (std::size_t i = lo; i != hi; ++i)
      force[i] = hs_small_force(int(i), small.position.data(), small.velocity.data(), grid.cell_of.data(),
                                grid.cell_start.data(), grid.cell_count.data(), grid.cell_particles.data(),
                                walls.data(), params);
  }, "small-small collision");
  // Runs are disjoint: each particle's body forces are added by one task.
  parallel::for_range(0, bodies.runs.size(), 1, [&](std::size_t lo, std::size_t hi) {
    for (std::size_t r = lo; r != hi; ++r) add_body_forces_in_run(small, grid, bodies, params, bodies.runs[r], force);
  }, "small-body collision");
}

unsigned int integrate_small_parallel(const SmallState& current, const std::vector<hs_float2>& force,
                                      std::span<const hs_float2> external_force, const PhysicsParams& physics,
                                      SmallState& next) {
  next.position.resize(current.position.size());
  next.velocity.resize(current.velocity.size());
  next.id = current.id;
  return parallel::reduce(
      0, current.position.size(), kGrain, kNoFailure,
      [&](std::size_t lo, std::size_t hi, unsigned int failure) {
        for (std::size_t i = lo; i != hi; ++i) {
          next.position[i] = current.position[i];
          next.velocity[i] = current.velocity[i];
          const int code = hs_integrate(&next.position[i], &next.velocity[i], force[i] + external_force[i],
                                        physics.small_inv_mass, physics.gravity, physics.dt, physics.small_radius);
          if (code != HS_STEP_OK) failure = std::min(failure, unsigned(current.id[i]) * 4u + unsigned(code));
        }
        return failure;
      },
      [](unsigned int a, unsigned int b) { return std::min(a, b); }, "integrate small");
}

}  // namespace hetsim
