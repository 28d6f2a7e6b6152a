// The cpu mode's small gather against the shared one, in one process: the
// same grid, the same particles, each repetition timing both in turn.
//   shared: hs_small_force per particle (what the kernel and the reference
//           run), over the oneTBB pool;
//   cpu:    fill_cell_ordered_copy + small_forces_parallel (four-wide tests
//           over the particles in cell order).
// The forces are compared bit for bit every repetition.
//
//   bench_cpu_gather [--settle N] [--repeats N] [--small N]
// --small N: the suite's wave machine scaled to N small particles instead of
// scenes/wavemachine.json (bodies removed: both gathers leave them out).
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "bench/bench_common.h"
#include "cl/gather.h"
#include "apps/output.h"
#include "scheduler/parallel.h"
#include "host/physics.h"
#include "host/reference.h"
#include "hetsim/simulation.h"
#include "scheduler/small_parallel.h"
#include "scheduler/step_common.h"
#include "bench/suite_scenes.h"

using namespace hetsim;

using bench::ms_since;

int main(int argc, char** argv) {
  bench::SettledWavemachine bed{300, 60};
  bench::Options options("bench_cpu_gather", "The cpu mode's small gather against the shared one, forces compared bit for bit");
  bed.add_options(options);
  options.parse(argc, argv);
  try {
    const Scene scene = bed.state(std::string(HETSIM_SOURCE_DIR) + "/scenes/wavemachine.json");
    const SmallState state = initial_small_state(scene);
    const PhysicsParams physics = derive_physics(scene);
    const hs_grid grid = make_small_grid(scene);
    const std::vector<hs_wall> walls = walls_at(scene, 0.0);
    const hs_small_params params = small_params(physics, grid, int(state.position.size()), int(walls.size()));
    CellGrid cells;
    build_grid_parallel(grid, state.position, state.id, cells);
    CellOrderedCopy copy;
    std::vector<hs_float2> shared_force(state.position.size());
    std::vector<hs_contact> shared_rows(state.contacts.size()), cpu_rows(state.contacts.size());
    Loads cpu;
    std::vector<double> shared_ms, cpu_ms;
    for (int r = 0; r < bed.repeats; ++r) {
      auto start = std::chrono::steady_clock::now();
      parallel::for_range(0, state.position.size(), 1024, [&](std::size_t lo, std::size_t hi) {
        for (std::size_t i = lo; i != hi; ++i)
          shared_force[i] = hs_small_force(int(i), state.position.data(), state.velocity.data(),
                                           state.angular_velocity.data(), state.id.data(), cells.cell_of.data(),
                                           cells.cell_start.data(), cells.cell_count.data(),
                                           cells.cell_particles.data(), walls.data(), params, state.contacts.data(),
                                           shared_rows.data())
                                .force;
      });
      shared_ms.push_back(ms_since(start));
      start = std::chrono::steady_clock::now();
      fill_cell_ordered_copy(state, cells, walls, params.radius, copy);
      small_forces_parallel(state, cpu_rows, cells, BodyContacts{}, params, copy, cpu);
      cpu_ms.push_back(ms_since(start));
      if (std::memcmp(shared_force.data(), cpu.force.data(), shared_force.size() * sizeof(hs_float2)) != 0) {
        std::fprintf(stderr, "bench_cpu_gather: the two gathers differ (a bug: they must agree bit for bit)\n");
        return 1;
      }
    }
    const double shared = percentiles(shared_ms).median, cpu_gather = percentiles(cpu_ms).median;
    std::printf("%s: %zu small particles after %d steps, %d repetitions, medians\n", scene.source.c_str(),
                state.position.size(), bed.settle, bed.repeats);
    std::printf("  shared gather (hs_small_force per particle)        %8.3f ms\n", shared);
    std::printf("  cpu gather (cell-ordered copy, four-wide tests)    %8.3f ms  (%.2f of the shared one)\n", cpu_gather,
                cpu_gather / shared);
    std::printf("  forces bit-identical in every repetition\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_cpu_gather: %s\n", e.what());
    return 1;
  }
}
