#include "small_parallel.h"

#include "parallel.h"
#include <algorithm>

#include "reference.h"
#include "step_common.h"

namespace hetsim {
namespace {
constexpr std::size_t kGrain = 1024;  // particles per task
}

void build_grid_parallel(const hs_grid& grid, std::span<const hs_float2> position, std::span<const std::int32_t> id,
                         CellGrid& out) {
  const std::size_t cells = std::size_t(grid.nx) * std::size_t(grid.ny);
  const std::size_t nx = std::size_t(grid.nx);
  out.grid = grid;
  out.cell_of.resize(position.size());
  // Cells, and the rows that hold any particle.
  struct Rows {
    std::size_t first, last;  // [first, last): none when first >= last
  };
  const Rows occupied = parallel::reduce(
      0, position.size(), kGrain, Rows{~std::size_t(0), 0},
      [&](std::size_t lo, std::size_t hi, Rows rows) {
        for (std::size_t i = lo; i != hi; ++i) {
          const int c = hs_cell_index(grid, position[i]);
          out.cell_of[i] = c;
          if (c < 0) continue;
          rows.first = std::min(rows.first, std::size_t(c) / nx);
          rows.last = std::max(rows.last, std::size_t(c) / nx + 1);
        }
        return rows;
      },
      [](Rows a, Rows b) { return Rows{std::min(a.first, b.first), std::max(a.last, b.last)}; }, "grid cells");
  // Only the occupied rows are counted, scanned and sorted. Every other row
  // keeps count 0 and start 0: an empty run wherever it is read, the same as
  // the full prefix sum gives (docs/performance.md, "Row window").
  if (out.cell_count.size() != cells) {
    out.cell_count.assign(cells, 0u);
    out.cell_start.assign(cells, 0u);
    out.window_first = out.window_last = 0;
  }
  std::fill(out.cell_count.begin() + std::ptrdiff_t(out.window_first), out.cell_count.begin() + std::ptrdiff_t(out.window_last), 0u);
  std::fill(out.cell_start.begin() + std::ptrdiff_t(out.window_first), out.cell_start.begin() + std::ptrdiff_t(out.window_last), 0u);
  const std::size_t first = occupied.first < occupied.last ? occupied.first * nx : 0;
  const std::size_t last = occupied.first < occupied.last ? occupied.last * nx : 0;
  out.window_first = first;
  out.window_last = last;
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
  // Each cell's end, then the particles placed backwards from it: the start
  // is what remains, with no cursor array to copy.
  unsigned int running = 0;
  for (std::size_t c = first; c < last; ++c) {
    running += out.cell_count[c];
    out.cell_start[c] = running;
  }
  out.cell_particles.resize(running);
  for (std::size_t i = position.size(); i-- > 0;)
    if (out.cell_of[i] >= 0) out.cell_particles[--out.cell_start[std::size_t(out.cell_of[i])]] = unsigned(i);
  // Insertion sort by id: cells hold a handful of particles, already in id
  // order unless Z-order sorting moved them, and then nearly so.
  for (std::size_t c = first; c < last; ++c) {
    const unsigned int n = out.cell_count[c];
    if (n < 2) continue;
    unsigned int* cell = out.cell_particles.data() + out.cell_start[c];
    for (unsigned int s = 1; s < n; ++s) {
      const unsigned int slot = cell[s];
      const std::int32_t key = id[slot];
      unsigned int t = s;
      for (; t > 0 && id[cell[t - 1]] > key; --t) cell[t] = cell[t - 1];
      cell[t] = slot;
    }
  }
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
