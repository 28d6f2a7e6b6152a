// Shared by the benchmarks: time a scene's steps in one mode.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "output.h"
#include "simulation.h"

namespace hetsim::bench {

struct Measurement {
  std::string name;
  Percentiles ms;
  double particle_steps_per_s = 0.0;
};

// Median (and p10/p90) wall-clock ms per step over `steps` steps after
// `warmup` steps; the final state is read back, so all work is done.
inline Measurement measure(const Scene& scene, const SimulationOptions& options, int warmup, int steps) {
  Simulation sim(scene, options);
  for (int i = 0; i < warmup; ++i) sim.step();
  std::vector<double> ms;
  for (int i = 0; i < steps; ++i) {
    const auto start = std::chrono::steady_clock::now();
    sim.step();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  }
  sim.particles();
  const Percentiles p = percentiles(ms);
  return {sim.description(), p, double(scene.small.size() + scene.large.size()) / (p.median * 1e-3)};
}

}  // namespace hetsim::bench
