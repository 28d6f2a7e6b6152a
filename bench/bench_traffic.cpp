// How far from the machine's limits (issue 7): this machine's STREAM-triad
// bandwidth, measured here; the work of a wave machine step, counted on the
// simulated state (cells, candidate pairs, contacts); from those, the memory
// traffic and arithmetic per particle-step of the small pipeline; and the
// floors they put under a step, against the measured ms of each mode.
//
// No hardware counters are reachable on this virtual machine (perf sees no
// CPU PMU), so the traffic is a model: the bytes each pass must move, from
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
#include "host/reference.h"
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

struct Counts {
  double cells = 0, small = 0, large = 0;
  double window_cells = 0;  // the row window's (occupied rows, one more each side)
  double candidates = 0, contacts = 0;              // small-small, per step (ordered pairs)
  double large_candidates = 0, large_contacts = 0;  // large-small
  double walls = 0;
};

Counts count_work(const Scene& scene, const SmallState& small, const LargeState& large) {
  const hs_grid grid = make_small_grid(scene);
  CellGrid cells;
  build_grid_reference(grid, small.position, small.id, cells);
  Counts k;
  k.cells = double(grid.nx) * double(grid.ny);
  k.small = double(small.position.size());
  k.large = double(large.position.size());
  k.walls = double(walls_at(scene, 0.0).size());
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
    const Scene start = small_count > 0 ? bench::scaled_wavemachine(small_count) : load_scene(scene_path);
    // The counts of a rocking, sloshing state, not of the initial lattice.
    Simulation settled(start, {Mode::cpu, ""});
    for (int i = 0; i < settle; ++i) settled.step();
    const Scene scene = settled.scene_now();
    SmallState small = initial_small_state(scene);
    LargeState large = initial_large_state(scene);
    const Counts k = count_work(scene, small, large);
    const double n = k.small + k.large;
    std::printf("%s after %d steps: %.0f small + %.0f large, %.0f cells (%.1f per small particle), %.0f in the row "
                "window (%.1f per small particle)\n",
                start.source.c_str(), settle, k.small, k.large, k.cells, k.cells / k.small, k.window_cells,
                k.window_cells / k.small);
    std::printf("per small particle: %.2f candidates, %.2f contacts; per large: %.1f small candidates, %.1f contacts\n",
                k.candidates / k.small, k.contacts / k.small, k.large_candidates / std::max(k.large, 1.0),
                k.large_contacts / std::max(k.large, 1.0));

    // Bytes each pass of the device's small pipeline must move (each array
    // touched once; 4-byte ints, 8-byte float2):
    const double P = k.small, C = k.window_cells;  // the device's passes cover the row window
    struct Pass {
      const char* name;
      double bytes;
    };
    const Pass passes[] = {
        {"clear cell counts and starts (row window)", 8 * C},
        {"grid_assign (pos, id in; cell, rank out; count RMW)", P * (8 + 4 + 4 + 4 + 8)},
        {"grid_rows (cell in)", P * 4},
        {"prefix sum of counts (2 reads, 1 write)", 12 * C},
        {"grid_scatter", P * (4 + 4 + 4 + 4)},
        {"grid_sort_cells (start, count per cell; ids, list per particle)", 8 * C + P * (4 + 8)},
        {"collide_small (own pos, vel, cell; 3 rows' start, count; force out)", P * (8 + 8 + 4 + 24 + 8)},
        {"integrate_small (pos, vel, force, external, id in; pos, vel out)", P * (8 + 8 + 8 + 8 + 4 + 8 + 8)},
    };
    double bytes = 0;
    std::printf("\nsmall pipeline, compulsory traffic per step:\n");
    for (const Pass& p : passes) {
      std::printf("  %-70s %8.2f MB  %6.1f B/particle\n", p.name, p.bytes * 1e-6, p.bytes / P);
      bytes += p.bytes;
    }
    const double cell_bytes = 8 * C + 12 * C + 8 * C;
    // Neighbour gathers: every candidate reads its index, position and velocity.
    const double gathered = k.candidates * (4 + 8 + 8) + k.large_candidates * (4 + 8 + 8);
    // Arithmetic (float operations in cl/hetsim_shared.h): a candidate costs
    // the distance test (6), a contact the force (about 45 with friction,
    // counting the square root and the divide as one each); each wall about
    // 20; integration 12. Large-small likewise.
    const double flops = (k.candidates + k.large_candidates) * 6 + (k.contacts + k.large_contacts) * 45 +
                         P * (k.walls * 20 + 12);
    std::printf("  total %.2f MB a step = %.1f B per particle-step (%.0f%% of it per-cell arrays); neighbour gathers "
                "%.1f B per particle-step more, from cache when sorted\n",
                bytes * 1e-6, bytes / n, 100.0 * cell_bytes / bytes, gathered / n);
    std::printf("  arithmetic: %.0f flops per particle-step\n", flops / n);
    // Peak: 2.1 GHz x 16 fp32 lanes (AVX-512) x 2 ports per core, without
    // fused multiply-add (the build turns contraction off for bit equality).
    const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
    const double peak_gflops = double(cores) * 2.1 * 16 * 2;
    const double floor_bw = bytes / (bandwidth * 1e9) * 1e3, floor_flops = flops / (peak_gflops * 1e9) * 1e3;
    std::printf("  floors: bandwidth %.3f ms a step (%.1f GB/s), arithmetic %.3f ms (%.0f GFLOP/s peak: %u cores x "
                "2.1 GHz x 16 lanes x 2 ports)\n",
                floor_bw, bandwidth, floor_flops, peak_gflops, cores);
    std::printf("\n%-14s %10s %14s %14s\n", "mode", "ms a step", "x bw floor", "achieved GB/s");
    for (const bench::ModeChoice& m : bench::kModes) {
      if (m.mode == Mode::hetero && !m.shared) continue;  // same traffic model as shared
      const bench::Measurement r = bench::measure(scene, {m.mode, device, 0, m.shared}, 5, steps);
      std::printf("%-14s %10.3f %14.1f %14.2f\n", m.label, r.ms.median, r.ms.median / floor_bw,
                  bytes / (r.ms.median * 1e-3) * 1e-9);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_traffic: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
