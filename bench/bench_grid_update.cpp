// The cpu step's grid update (update_grid_parallel) against its counting
// sort (build_grid_parallel from the known cells), for a share of the small
// particles changing cell: where the update stops paying, which sets the
// share past which the step builds instead.
// From the wave machine settled for --settle steps, each round moves
// n / share particles one cell, nine in ten up or down a row (as at 50K,
// where 93 % of the changes cross a row) and the rest sideways, then times
// both on the same grid and checks that they agree bit for bit.
//
//   bench_grid_update [--settle N] [--repeats N] [--small N]
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "bench/bench_common.h"
#include "bench/suite_scenes.h"
#include "hetsim/simulation.h"
#include "host/physics.h"
#include "scheduler/small_parallel.h"

using namespace hetsim;
using bench::ms_since;

namespace {

// n / share particles, none in the window's first or last row (so the rows
// the particles occupy stay the same), moved to the centre of a cell next
// to theirs.
std::vector<hs_float2> moved_positions(const hs_grid& grid, const CellGrid& cells, std::vector<hs_float2> position,
                                       std::size_t share, std::mt19937& rng) {
  const std::size_t nx = std::size_t(grid.nx), first_row = cells.window_first / nx, last_row = cells.window_last / nx;
  const float cell = 1.0f / grid.inv_cell_size;
  std::size_t moved = 0;
  std::vector<bool> picked(position.size(), false);
  while (moved < position.size() / share) {
    const std::size_t i = rng() % position.size();
    const int c = cells.cell_of[i];
    if (c < 0 || picked[i]) continue;
    const std::size_t y = std::size_t(c) / nx, x = std::size_t(c) % nx;
    if (y <= first_row || y + 1 >= last_row) continue;
    std::size_t to_x = x, to_y = y;
    const unsigned int way = rng() % 20;
    if (way < 18) to_y = way % 2 ? y + 1 : y - 1;
    else to_x = way % 2 ? std::min(x + 1, nx - 1) : (x > 0 ? x - 1 : x + 1);
    position[i] = {grid.origin_x + (float(to_x) + 0.5f) * cell, grid.origin_y + (float(to_y) + 0.5f) * cell};
    picked[i] = true;
    ++moved;
  }
  return position;
}

}  // namespace

int main(int argc, char** argv) {
  bench::SettledWavemachine bed{3000, 40};
  bench::Options options("bench_grid_update",
                         "The cpu step's grid update against its counting sort, by the share of particles that move");
  bed.add_options(options);
  options.parse(argc, argv);
  try {
    const Scene scene = bed.state(std::string(HETSIM_SOURCE_DIR) + "/scenes/wavemachine.json");
    const SmallState state = initial_small_state(scene);
    const hs_grid grid = make_small_grid(scene);
    CellGrid kept;
    build_grid_parallel(grid, state.position, state.id, kept);
    std::printf("%s: %zu small particles after %d steps, window of %zu cells, %d repetitions, medians\n",
                scene.source.c_str(), state.position.size(), bed.settle, kept.window_last - kept.window_first, bed.repeats);
    std::printf("  %8s %8s %12s %12s %8s\n", "1 in", "moved", "update, ms", "build, ms", "ratio");
    std::mt19937 rng(5);
    GridUpdateScratch scratch;
    for (const std::size_t share : {1000u, 500u, 200u, 100u, 64u, 32u, 16u}) {
      const std::vector<hs_float2> position = moved_positions(grid, kept, state.position, share, rng);
      KnownCells known;
      known.survey = survey_cells(grid, position, known.cell_of);
      std::vector<unsigned int> moved;
      for (std::size_t i = 0; i < position.size(); ++i)
        if (known.cell_of[i] != kept.cell_of[i]) moved.push_back(unsigned(i));
      std::vector<double> update_ms, build_ms;
      for (int r = 0; r < bed.repeats; ++r) {
        CellGrid updated = kept, built = kept;
        updated.cell_of = built.cell_of = known.cell_of;
        // The threshold off: the update is timed at every share.
        auto start = std::chrono::steady_clock::now();
        const bool served = update_grid_parallel(state.id, kept.cell_of, moved, known.survey, scratch, updated,
                                                 position.size());
        update_ms.push_back(ms_since(start));
        start = std::chrono::steady_clock::now();
        build_grid_parallel(grid, position, state.id, built, &known.survey);
        build_ms.push_back(ms_since(start));
        if (!served || updated.cell_particles != built.cell_particles || updated.cell_start != built.cell_start ||
            updated.cell_count != built.cell_count) {
          std::fprintf(stderr, "bench_grid_update: the update %s (a bug)\n",
                       served ? "differs from the build" : "refused moves inside the window");
          return 1;
        }
      }
      const double update = percentiles(update_ms).median, build = percentiles(build_ms).median;
      std::printf("  %8zu %8zu %12.4f %12.4f %8.2f\n", share, moved.size(), update, build, update / build);
    }
    std::printf("  grids bit-identical in every repetition\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_grid_update: %s\n", e.what());
    return 1;
  }
}
