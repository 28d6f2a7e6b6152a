// How far from the machine's limits (issues 7 and 18): this machine's
// STREAM-triad bandwidth, measured here; the work of a wave machine step,
// counted on the simulated state (cells, candidate pairs, neighbour-list
// entries, contacts, list rebuilds); from those, the memory traffic and
// arithmetic per particle-step of the small pipeline, searching the grid
// every step or walking neighbour lists; and the floors they put under a
// step, against the measured ms of each mode (each on the path it takes by
// default: lists on the device, the grid in the reference, and in the cpu
// mode the grid updated from last step's, with its copy into cell order).
//
// No hardware counters are reachable on this virtual machine (perf sees no
// CPU PMU), so the clock is timed (a chain of dependent adds) and each
// mode's time is also given in core cycles a particle-step, and the traffic
// is a model: the bytes each pass must move, from
// the measured counts; the gathers of neighbours, which hit cache when the
// particles are Z-sorted, are reported separately.
//
//   bench_traffic [--scene FILE | --small N] [--settle STEPS] [--steps N] [--device D]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

#include "bench/bench_common.h"
#include "cl/grid.h"
#include "cl/neighbours.h"
#include "host/reference.h"
#include "scheduler/small_parallel.h"
#include "bench/suite_scenes.h"

using namespace hetsim;

namespace {

// STREAM triad a = b + s c over arrays far larger than the caches, on every
// core; the best of 10 rounds, counting 24 bytes an element as STREAM does.
double stream_triad_gb_per_s() {
  const std::size_t n = std::size_t(1) << 24;  // 128 MiB per array
  std::vector<double> a(n, 0.0), b(n, 1.0), c(n, 2.0);
  const unsigned threads = std::max(1u, std::thread::hardware_concurrency());
  double best = 1e30;
  for (int round = 0; round < 10; ++round) {
    const auto start = std::chrono::steady_clock::now();
    std::vector<std::thread> pool;
    for (unsigned t = 0; t < threads; ++t)
      pool.emplace_back([&, t] {
        const std::size_t lo = n * t / threads, hi = n * (t + 1) / threads;
        for (std::size_t i = lo; i < hi; ++i) a[i] = b[i] + 3.0 * c[i];
      });
    for (std::thread& th : pool) th.join();
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  if (a[n / 2] != 7.0) std::fprintf(stderr, "bench_traffic: triad check failed\n");
  return 24.0 * double(n) / best * 1e-9;
}

// The core's clock: a chain of dependent integer adds, one a cycle on any
// x86 core of the last decade, timed on one thread; the best of 5 rounds.
// 0 where it cannot be measured (another architecture).
double core_clock_ghz() {
#if defined(__x86_64__)
  constexpr long kAdds = 400'000'000;
  double best = 1e30;
  for (int round = 0; round < 5; ++round) {
    long chain = 0;
    const auto start = std::chrono::steady_clock::now();
    for (long i = 0; i < kAdds; i += 4) asm volatile("add $1, %0\n\tadd $1, %0\n\tadd $1, %0\n\tadd $1, %0" : "+r"(chain));
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    if (chain != kAdds) std::fprintf(stderr, "bench_traffic: clock check failed\n");
  }
  return double(kAdds) / best * 1e-9;
#else
  return 0.0;
#endif
}

struct Counts {
  double cells = 0, small = 0, large = 0;
  double window_cells = 0;  // the row window's (occupied rows, one more each side)
  double candidates = 0, contacts = 0;              // small-small, per step (ordered pairs)
  double list_entries = 0;                          // in the lists of reach 2 r + skin
  double wall_contacts = 0;
  double large_candidates = 0, large_contacts = 0;  // large-small
  double walls = 0;
  // The cpu step's grid update into the next step: the particles that
  // changed cell, the slots of the regions it rewrites, the cells it edits.
  double moves = 0, update_slots = 0, update_cells = 0;
};

// What update_grid_parallel does from `before`'s grid to `after`'s (one
// step later, the same slots), into k; false where the step would build.
bool count_update(const Scene& scene, const SmallState& before, const SmallState& after, Counts& k) {
  const hs_grid grid = make_small_grid(scene);
  CellGrid kept;
  build_grid_parallel(grid, before.position, before.id, kept);
  std::vector<int> next_cells;
  const CellSurvey survey = survey_cells(grid, after.position, next_cells);
  std::vector<unsigned int> moved;
  for (std::size_t i = 0; i < next_cells.size(); ++i)
    if (next_cells[i] != kept.cell_of[i]) moved.push_back(unsigned(i));
  const std::vector<int> previous = kept.cell_of;
  kept.cell_of = next_cells;
  GridUpdateScratch scratch;
  if (!update_grid_parallel(after.id, previous, moved, survey, scratch, kept, after.position.size() / kGridUpdateShare))
    return false;
  k.moves = double(moved.size());
  for (const GridUpdateScratch::SlotRange& r : scratch.regions) k.update_slots += double(r.end - r.begin);
  for (const CellGrid::CellRange& r : kept.changed) k.update_cells += double(r.last - r.first + 1);
  return true;
}

Counts count_work(const Scene& scene, const SmallState& small, const LargeState& large, float skin) {
  const hs_grid grid = make_small_grid(scene);
  CellGrid cells;
  build_grid_reference(grid, small.position, small.id, cells);
  const std::vector<hs_wall> walls = walls_at(scene, 0.0);
  Counts k;
  k.cells = double(grid.nx) * double(grid.ny);
  k.small = double(small.position.size());
  k.large = double(large.position.size());
  k.walls = double(walls.size());
  hs_small_params p{};
  p.grid = grid;
  p.list_reach = 2.0f * scene.small_radius + skin;
  const std::size_t n = small.position.size();
  std::vector<unsigned int> list(n * HS_LIST_WIDTH), count(n);
  std::vector<hs_float2> origin(n);
  for (std::size_t i = 0; i < n; ++i) {
    hs_build_small_list(int(i), small.position.data(), cells.cell_of.data(), cells.cell_start.data(),
                        cells.cell_count.data(), cells.cell_particles.data(), p, list.data(), count.data(),
                        origin.data());
    if (count[i] <= HS_LIST_WIDTH) k.list_entries += count[i];
    for (const hs_wall& w : walls)
      k.wall_contacts += hs_touching(hs_wall_closest_point(w, small.position[i]) - small.position[i], scene.small_radius);
  }
  int row_lo = grid.ny, row_hi = -1;
  for (int c : cells.cell_of)
    if (c >= 0) {
      row_lo = std::min(row_lo, c / grid.nx);
      row_hi = std::max(row_hi, c / grid.nx);
    }
  k.window_cells = row_hi < row_lo ? 0.0 : double(std::min(grid.ny, row_hi + 2) - std::max(0, row_lo - 1)) * grid.nx;
  const float reach = 2.0f * scene.small_radius;
  for (std::size_t i = 0; i < small.position.size(); ++i) {
    const int c = cells.cell_of[i];
    if (c < 0) continue;
    const int cx = c % grid.nx, cy = c / grid.nx;
    for (int y = std::max(0, cy - 1); y <= std::min(grid.ny - 1, cy + 1); ++y) {
      const std::size_t row = std::size_t(y) * std::size_t(grid.nx);
      const unsigned begin = cells.cell_start[row + std::size_t(std::max(0, cx - 1))];
      const std::size_t last = row + std::size_t(std::min(grid.nx - 1, cx + 1));
      const unsigned end = cells.cell_start[last] + cells.cell_count[last];
      for (unsigned s = begin; s < end; ++s) {
        const unsigned j = cells.cell_particles[s];
        if (j == i) continue;
        ++k.candidates;
        k.contacts += hs_touching(small.position[j] - small.position[i], reach);
      }
    }
  }
  for (std::size_t i = 0; i < large.position.size(); ++i) {
    const float r = large.radius[i] + scene.small_radius;
    int x0, x1, y0, y1;
    hs_cell_span(large.position[i].x - r, large.position[i].x + r, grid.origin_x, grid.inv_cell_size, grid.nx, &x0, &x1);
    hs_cell_span(large.position[i].y - r, large.position[i].y + r, grid.origin_y, grid.inv_cell_size, grid.ny, &y0, &y1);
    for (int y = y0; y <= y1 && x0 <= x1; ++y) {
      const std::size_t row = std::size_t(y) * std::size_t(grid.nx);
      const unsigned begin = cells.cell_start[row + std::size_t(x0)];
      const unsigned end = cells.cell_start[row + std::size_t(x1)] + cells.cell_count[row + std::size_t(x1)];
      for (unsigned s = begin; s < end; ++s) {
        ++k.large_candidates;
        k.large_contacts += hs_touching(small.position[cells.cell_particles[s]] - large.position[i], r);
      }
    }
  }
  return k;
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_path = std::string(HETSIM_SOURCE_DIR) + "/scenes/wavemachine.json", device;
  long long small_count = 0;
  int settle = 2000, steps = 40;
  bench::Options options("bench_traffic", "Bandwidth, traffic and arithmetic per particle-step against the floors");
  options.text("--scene", scene_path, "the scene", "FILE")
      .count("--small", small_count, "the suite's wave machine scaled to N small particles instead of --scene", 0LL)
      .count("--settle", settle, "steps before the counts are taken", 0)
      .count("--steps", steps, "timed steps", 1)
      .device(device)
      .parse(argc, argv);
  try {
    const double bandwidth = stream_triad_gb_per_s();
    std::printf("STREAM triad, %u threads: %.1f GB/s\n", std::max(1u, std::thread::hardware_concurrency()), bandwidth);
    const double clock_ghz = core_clock_ghz();
    if (clock_ghz > 0.0) std::printf("core clock (a chain of dependent adds, one thread): %.2f GHz\n", clock_ghz);
    const Scene start = small_count > 0 ? bench::scaled_wavemachine(small_count) : load_scene(scene_path);
    // The counts of a rocking, sloshing state, not of the initial lattice.
    Simulation settled(start, {Mode::cpu, ""});
    for (int i = 0; i < settle; ++i) settled.step();
    const SimulationState settled_state = settled.state();
    const Scene scene = settled.scene_now();
    const float skin = start.neighbour_skin.value_or(kDefaultNeighbourSkin) * start.small_radius;
    Counts k = count_work(scene, initial_small_state(scene), initial_large_state(scene), skin);
    settled.step();
    const bool updated = count_update(scene, initial_small_state(scene), initial_small_state(settled.scene_now()), k);
    // How often the lists are rebuilt from here: the device's default skin,
    // over the timed steps' span, in the cpu mode (the same rebuilds in
    // every mode: they follow the motion alone).
    double rebuild_interval = 0.0;
    {
      Scene listed = start;
      listed.neighbour_skin = skin / start.small_radius;
      Simulation sim(listed, {Mode::cpu, ""});
      sim.restore(settled_state);
      const int span = std::max(steps, 200);
      for (int i = 0; i < span; ++i) sim.step();
      rebuild_interval = double(span) / double(std::max(1LL, sim.neighbour_list_builds()));
    }
    const double n = k.small + k.large;
    std::printf("%s after %d steps: %.0f small + %.0f large, %.0f cells (%.1f per small particle), %.0f in the row "
                "window (%.1f per small particle)\n",
                start.source.c_str(), settle, k.small, k.large, k.cells, k.cells / k.small, k.window_cells,
                k.window_cells / k.small);
    std::printf("per small particle: %.2f grid candidates, %.2f list entries (skin %.2f r, rebuilt every %.1f "
                "steps), %.2f contacts, %.2f wall contacts; per large: %.1f small candidates, %.1f contacts\n",
                k.candidates / k.small, k.list_entries / k.small, skin / start.small_radius, rebuild_interval,
                k.contacts / k.small, k.wall_contacts / k.small, k.large_candidates / std::max(k.large, 1.0),
                k.large_contacts / std::max(k.large, 1.0));
    if (updated)
      std::printf("the cpu step's grid update into the next step: %.0f particles changed cell (1 in %.0f); it "
                  "rewrites %.0f slots and %.0f cells\n",
                  k.moves, k.small / std::max(k.moves, 1.0), k.update_slots, k.update_cells);
    else
      std::printf("the cpu step builds the next step's grid (too many moves, or the row window changed)\n");

    // Bytes each pass of the device's small pipeline must move (each array
    // touched once; 4-byte ints and floats, 8-byte float2, 12-byte contact
    // entries). A contact-table row is read and written up to its end
    // marker: (contacts + 1) entries each way.
    const double P = k.small, C = k.window_cells;  // the device's passes cover the row window
    const double rows = 2.0 * 12.0 * (k.contacts + k.wall_contacts + P);
    // U: the cpu step, which updates last step's grid (where it builds, it
    // is set against the grid path).
    struct Pass {
      const char* name;
      double bytes;
      bool grid_path, list_path, update_path;
    };
    const Pass passes[] = {
        {"clear cell counts and starts (row window)", 8 * C, true, true, false},
        {"grid_assign (pos, id in; cell, rank out; count RMW)", P * (8 + 4 + 4 + 4 + 8), true, true, false},
        {"grid_rows (cell in)", P * 4, true, true, false},
        {"prefix sum of counts (2 reads, 1 write)", 12 * C, true, true, false},
        {"grid_scatter", P * (4 + 4 + 4 + 4), true, true, false},
        {"grid_sort_cells (start, count per cell; ids, list per particle)", 8 * C + P * (4 + 8), true, true, false},
        {"grid update (moves' cells, ids; regions' slots to scratch and back; edited cells' start, count)",
         k.moves * 16 + k.update_slots * 16 + k.update_cells * 16, false, false, true},
        {"copy into cell order (slot's particle; pos, cell in; x, y, cell out)", P * (4 + 8 + 4 + 12), false, false,
         true},
        {"row runs of the changed cells (3 cells' start, count in; run out); wall marks (window)",
         k.update_cells * 32 + C, false, false, true},
        {"collide_small (pos, vel, spin, cell; 3 rows' start, count; force, torque out; rows)",
         P * (8 + 8 + 4 + 4 + 24 + 12) + rows, true, false, false},
        {"cpu gather (x, y, cell, slot's particle; vel, spin; run, marks per cell; force, torque out; rows)",
         P * (12 + 4 + 8 + 4 + 12) + 9 * C + rows, false, false, true},
        {"build_small_lists / interval (pos, cell, 5 rows; entries, count, origin out)",
         (P * (8 + 4 + 40 + 4 + 8) + 4 * k.list_entries) / rebuild_interval, false, true, false},
        {"collide_small_listed (pos, vel, spin, cell, count, entries; force, torque out; rows)",
         P * (8 + 8 + 4 + 4 + 4 + 12) + 4 * k.list_entries + rows, false, true, false},
        {"integrate_small (pos, vel, angle, spin, force, torque, external x2, id; 4 out)", P * (52 + 24), true, true,
         false},
        // The cpu mode's: the reactions are in the loads already
        // (LargeParallel::merge_into), and the ids stay in both state
        // buffers while no reorder moves them (integrate_small_parallel's
        // copy_ids).
        {"cpu integration (pos, vel, angle, spin, force, torque; 4 out)", P * (36 + 24), false, false, true},
        {"the next cells, in the integration (last step's cell in; cell out)", P * 8, false, false, true},
        {"mark_outgrown_lists (pos, origin)", P * 16, false, true, false},
    };
    std::printf("\nsmall pipeline, compulsory traffic per step (G: the grid path, L: the lists, U: the cpu step's "
                "updated grid):\n");
    double grid_bytes = 0, list_bytes = 0, update_bytes = 0, cell_bytes = 0;
    for (const Pass& p : passes) {
      std::printf("  %s%s%s %-96s %8.2f MB  %6.1f B/particle\n", p.grid_path ? "G" : " ", p.list_path ? "L" : " ",
                  p.update_path ? "U" : " ", p.name, p.bytes * 1e-6, p.bytes / P);
      if (p.grid_path) grid_bytes += p.bytes;
      if (p.list_path) list_bytes += p.bytes;
      if (p.update_path) update_bytes += p.bytes;
    }
    if (!updated) update_bytes = grid_bytes;  // the step builds: the grid path's
    cell_bytes = 8 * C + 12 * C + 8 * C;
    // Neighbour gathers: the grid path reads each candidate's index and
    // position, the lists each entry's position; both read a contact's
    // velocity, spin and id.
    const double grid_gathers = k.candidates * (4 + 8) + k.contacts * 16 + k.large_candidates * (4 + 8 + 8);
    const double list_gathers = k.list_entries * 8 + k.contacts * 16 + k.large_candidates * (4 + 8 + 8);
    // Arithmetic (float operations in cl/contact.h and cl/neighbours.h): a
    // candidate or list entry costs the distance test (6), a touching entry
    // the lists' cell test (6 more), a contact under the spring law about 50
    // (the square root and the divide counted as one each); a wall's line
    // test about 8 and its contact 50; integration with rotation 18.
    // Large-small likewise.
    const double contact_flops = (k.contacts + k.large_contacts + k.wall_contacts) * 50 + P * (k.walls * 8 + 18);
    const double grid_flops = (k.candidates + k.large_candidates) * 6 + contact_flops;
    const double list_flops = (k.list_entries + k.large_candidates) * 6 + k.contacts * 6 + contact_flops;
    std::printf("  grid path: %.2f MB a step = %.1f B per particle-step (%.0f%% per-cell arrays), gathers %.1f B "
                "more from cache, %.0f flops\n",
                grid_bytes * 1e-6, grid_bytes / n, 100.0 * cell_bytes / grid_bytes, grid_gathers / n, grid_flops / n);
    std::printf("  lists:     %.2f MB a step = %.1f B per particle-step, gathers %.1f B more from cache, %.0f flops\n",
                list_bytes * 1e-6, list_bytes / n, list_gathers / n, list_flops / n);
    std::printf("  updated:   %.2f MB a step = %.1f B per particle-step (the grid path's gathers and flops)\n",
                update_bytes * 1e-6, update_bytes / n);
    // Peak: the measured clock (2.1 GHz where none was) x 16 fp32 lanes
    // (AVX-512) x 2 ports per core, without fused multiply-add (the build
    // turns contraction off for bit equality).
    const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
    const double peak_clock_ghz = clock_ghz > 0.0 ? clock_ghz : 2.1;
    const double peak_gflops = double(cores) * peak_clock_ghz * 16 * 2;
    const auto floor_ms = [&](double bytes) { return bytes / (bandwidth * 1e9) * 1e3; };
    std::printf("  floors: bandwidth %.3f ms a step with the grid, %.3f with lists, %.3f with the updated grid "
                "(%.1f GB/s); arithmetic %.3f ms (%.0f GFLOP/s peak: %u cores x %.2f GHz x 16 lanes x 2 ports)\n",
                floor_ms(grid_bytes), floor_ms(list_bytes), floor_ms(update_bytes), bandwidth,
                std::min(grid_flops, list_flops) / (peak_gflops * 1e9) * 1e3, peak_gflops, cores, peak_clock_ghz);
    // Core cycles a particle-step: what every core spends (the pool and
    // PoCL use them all) at the measured clock, the unit an instruction
    // count (cachegrind) compares with. The clock is one busy core's, so
    // with every core busy this is an upper bound.
    std::printf("\n%-14s %-8s %10s %14s %14s %16s\n", "mode", "path", "ms a step", "x bw floor", "achieved GB/s",
                "cycles/p-step");
    for (const bench::ModeChoice& m : bench::kModes) {
      if (m.mode == Mode::hetero && !m.shared) continue;  // same traffic model as shared
      // Each mode's default path (docs/scenes.md): lists on the device, the
      // grid in the reference, the updated grid in the cpu mode.
      const bool lists = m.mode == Mode::hetero || m.mode == Mode::gpu, update = m.mode == Mode::cpu && updated;
      const double bytes = lists ? list_bytes : update ? update_bytes : grid_bytes;
      const bench::Measurement r = bench::measure(start, {m.mode, device, 0, m.shared}, 5, steps, &settled_state);
      char cycles[32] = "not measured";
      if (clock_ghz > 0.0)
        std::snprintf(cycles, sizeof cycles, "%.0f", r.ms.median * 1e-3 * clock_ghz * 1e9 * double(cores) / n);
      std::printf("%-14s %-8s %10.3f %14.1f %14.2f %16s\n", m.label, lists ? "lists" : update ? "updated" : "grid",
                  r.ms.median, r.ms.median / floor_ms(bytes), bytes / (r.ms.median * 1e-3) * 1e-9, cycles);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_traffic: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
