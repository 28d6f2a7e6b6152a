// Z-order sorting benchmark (issue 4), on the wavemachine's small particles.
//  1. Small-small collision time with the particles in three array orders:
//     scrambled (what a long-mixed fluid looks like), the scene's fill order
//     (row by row: already coherent), and Z-sorted. Device time of
//     collide_small (PoCL, profiling events) and host time of the cpu mode's
//     parallel gather.
//  2. Per-step cost of sorting nearly sorted keys (sorted last step, then one
//     step of motion): the incremental block transition sort against a full
//     std::sort and a parallel radix sort.
//  3. The copy mode's round trip for sorting (read positions, write the
//     order) against the shared mode's mapping.
//
//   bench_sort [--steps N] [--mix-steps N] [--device D]
#include <chrono>
#include <cstdio>
#include <map>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "bench/bench_common.h"
#include "host/cl_small_pipeline.h"
#include "apps/output.h"
#include "host/physics.h"
#include "host/reference.h"
#include "hetsim/simulation.h"
#include "scheduler/small_parallel.h"
#include "scheduler/zorder_sort.h"

using namespace hetsim;
using bench::ms_since;

namespace {

SmallState reordered(const SmallState& s, const std::vector<std::uint32_t>& order) {
  SmallState out = s;
  SmallOrderScratch scratch;
  apply_order(order, out, scratch);
  return out;
}

struct CollisionTimes {
  double device_ms, host_ms;
};

CollisionTimes collision_times(const Scene& scene, const SmallState& state, const std::string& device, int steps) {
  const PhysicsParams physics = derive_physics(scene);
  const hs_grid grid = make_small_grid(scene);
  const std::vector<hs_wall> walls = walls_at(scene, 0.0);
  hs_small_params params = small_params(physics, grid, int(state.position.size()), int(walls.size()));
  params.list_reach = 0.0f;  // the grid path on both sides: how its gathers depend on the order
  ClSmallPipeline pipeline(select_device(device), grid, state.position.size(), walls.size(), true);
  pipeline.upload(state);
  pipeline.set_walls(walls);
  pipeline.set_params(params);
  std::vector<double> device_ms, host_ms;
  CellGrid cells;
  Loads loads;
  std::vector<hs_contact> next_contacts(state.contacts.size());
  CellOrderedCopy copy;
  build_grid_parallel(grid, state.position, state.id, cells);
  for (int s = 0; s < steps + 3; ++s) {
    pipeline.build_grid();
    pipeline.collide();
    pipeline.queue().finish();
    for (const LaunchLog::Timing& t : pipeline.launch_log().collect())
      if (std::string(t.name) == "collide_small" && s >= 3) device_ms.push_back(t.ms);
    const auto start = std::chrono::steady_clock::now();
    fill_cell_ordered_copy(state, cells, walls, params.radius, copy);  // reads the arrays in their order
    small_forces_parallel(state, next_contacts, cells, BodyContacts{}, params, copy, loads);
    if (s >= 3) host_ms.push_back(ms_since(start));
  }
  return {percentiles(device_ms).median, percentiles(host_ms).median};
}

}  // namespace

int main(int argc, char** argv) {
  int steps = 50, mix_steps = 200;
  std::string device;
  bench::Options options("bench_sort", "Z-order sorting of the small particles: the small-small collision's time in "
                                       "fill, sorted and mixed order, and the sorts' cost");
  options.count("--steps", steps, "timed steps", 1)
      .count("--mix-steps", mix_steps, "steps that let the fluid move first", 0)
      .device(device)
      .parse(argc, argv);
  try {
    Scene scene = load_scene(std::string(HETSIM_SOURCE_DIR) + "/scenes/wavemachine.json");
    // Let the fluid move first, then take its state in id (fill) order.
    {
      Simulation sim(scene, {Mode::cpu, ""});
      for (int s = 0; s < mix_steps; ++s) sim.step();
      for (const ParticleRecord& p : sim.particles())
        if (p.group == Group::small) scene.small[std::size_t(p.id)] = {p.x, p.y, p.vx, p.vy};
    }
    scene.large.clear();  // the small-small collision alone
    const hs_grid grid = make_small_grid(scene);
    const SmallState fill_order = initial_small_state(scene);
    std::vector<std::uint32_t> order(fill_order.position.size());
    std::iota(order.begin(), order.end(), 0u);
    std::shuffle(order.begin(), order.end(), std::mt19937(1));
    const SmallState scrambled = reordered(fill_order, order);
    SmallReorder full(SortMode::full);
    full.find_order(grid, scrambled.position, scrambled.id, order);
    const SmallState sorted = reordered(scrambled, order);

    std::printf("wavemachine small particles (%zu), after %d steps of motion; medians over %d steps\n\n",
                fill_order.position.size(), mix_steps, steps);
    std::printf("1. small-small collision time by array order\n");
    std::printf("   %-12s %22s %24s\n", "order", "device collide_small ms", "host (cpu mode) gather ms");
    std::map<std::string, CollisionTimes> times;
    for (const auto& [name, state] : {std::pair<const char*, const SmallState*>{"scrambled", &scrambled},
                                      {"fill order", &fill_order},
                                      {"Z-sorted", &sorted}}) {
      times[name] = collision_times(scene, *state, device, steps);
      std::printf("   %-12s %22.3f %24.3f\n", name, times[name].device_ms, times[name].host_ms);
    }
    std::printf("   scrambled / Z-sorted: device %.2fx, host %.2fx\n\n",
                times["scrambled"].device_ms / times["Z-sorted"].device_ms,
                times["scrambled"].host_ms / times["Z-sorted"].host_ms);

    // 2. Sort costs on nearly sorted keys: sorted at one step, keys of the next.
    Simulation sim(scene, {Mode::cpu, "", 0, true, SortMode::full});
    sim.step();
    std::vector<double> incremental_ms, std_sort_ms, radix_ms;
    int passes_total = 0, converged = 0;
    std::vector<std::uint64_t> keys, work, scratch;
    BlockTransitionSort transition;
    for (int s = 0; s < steps; ++s) {
      sim.step();  // sorts (full) at its start, then moves the particles
      const std::vector<std::int32_t> ids = sim.small_slot_ids();
      const std::vector<ParticleRecord>& particles = sim.particles();
      keys.resize(ids.size());
      for (std::size_t k = 0; k < ids.size(); ++k) {
        const ParticleRecord& p = particles[std::size_t(ids[k])];
        keys[k] = zorder_key(grid, {p.x, p.y}, ids[k]);
      }
      work = keys;
      auto start = std::chrono::steady_clock::now();
      const SortStats stats = transition.sort(work, SmallReorder::kMaxPasses);
      incremental_ms.push_back(ms_since(start));
      passes_total += stats.passes;
      converged += stats.sorted ? 1 : 0;
      work = keys;
      start = std::chrono::steady_clock::now();
      std::sort(work.begin(), work.end());
      std_sort_ms.push_back(ms_since(start));
      work = keys;
      start = std::chrono::steady_clock::now();
      radix_sort_parallel(work, scratch);
      radix_ms.push_back(ms_since(start));
    }
    const double incremental = percentiles(incremental_ms).median, std_sort = percentiles(std_sort_ms).median,
                 radix = percentiles(radix_ms).median;
    std::printf("2. sorting nearly sorted keys, per step (%zu keys)\n", keys.size());
    std::printf("   incremental block transition sort %8.3f ms (%.1f passes on average, sorted in %d of %d steps)\n",
                incremental, double(passes_total) / steps, converged, steps);
    std::printf("   full std::sort                    %8.3f ms  (incremental / std::sort %.3f)\n", std_sort,
                incremental / std_sort);
    std::printf("   parallel radix sort               %8.3f ms  (incremental / radix %.3f)\n\n", radix,
                incremental / radix);

    // 3. What sorting costs the copy mode: the positions read back and the
    // order written, against mapping in place.
    std::printf("3. host access to the positions for sorting, per step\n");
    for (MemoryMode memory : {MemoryMode::shared, MemoryMode::copy}) {
      const std::vector<hs_wall> walls = walls_at(scene, 0.0);
      ClSmallPipeline pipeline(select_device(device), grid, sorted.position.size(), walls.size(), false, memory);
      pipeline.upload(sorted);
      std::vector<double> ms;
      std::iota(order.begin(), order.end(), 0u);
      for (int s = 0; s < steps; ++s) {
        const auto start = std::chrono::steady_clock::now();
        pipeline.apply_order(order);
        pipeline.positions_for_host();
        pipeline.release_positions();
        pipeline.queue().finish();
        ms.push_back(ms_since(start));
      }
      std::printf("   %-6s: apply an order and hand the positions to the host %.3f ms\n", memory_mode_name(memory),
                  percentiles(ms).median);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_sort: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
