// Shared by the benchmarks: time a scene's steps in one mode.
#pragma once

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "apps/output.h"
#include "hetsim/simulation.h"

namespace hetsim::bench {

struct Measurement {
  std::string name;
  Percentiles ms;
  double particle_steps_per_s = 0.0;
};

// The execution and memory modes the benchmarks compare, in the order they
// report them.
struct ModeChoice {
  const char* label;
  Mode mode;
  bool shared;     // hetero mode: zero-copy buffers (else explicit copies)
  bool uses_pool;  // its CPU work runs on the oneTBB pool: worth a thread sweep
};
inline constexpr ModeChoice kModes[] = {{"hetero-shared", Mode::hetero, true, true},
                                        {"hetero-copy", Mode::hetero, false, true},
                                        {"gpu", Mode::gpu, true, false},
                                        {"cpu", Mode::cpu, true, true},
                                        {"reference", Mode::reference, true, false}};

// Repeated rounds on a noisy machine: the median over the rounds of each
// round's median, p10 and p90.
inline Percentiles median_of_rounds(const std::vector<Percentiles>& rounds) {
  std::vector<double> median, p10, p90;
  for (const Percentiles& r : rounds) {
    median.push_back(r.median);
    p10.push_back(r.p10);
    p90.push_back(r.p90);
  }
  return {percentiles(median).median, percentiles(p10).median, percentiles(p90).median};
}

inline double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

// Median (and p10/p90) wall-clock ms per step over `steps` steps after
// `warmup` steps; the final state is read back, so all work is done.
inline Measurement measure(const Scene& scene, const SimulationOptions& options, int warmup, int steps) {
  Simulation sim(scene, options);
  for (int i = 0; i < warmup; ++i) sim.step();
  std::vector<double> ms;
  for (int i = 0; i < steps; ++i) {
    const auto start = std::chrono::steady_clock::now();
    sim.step();
    ms.push_back(ms_since(start));
  }
  sim.particles();
  const Percentiles p = percentiles(ms);
  return {sim.description(), p, double(scene.small.size() + scene.large.size()) / (p.median * 1e-3)};
}

// Command-line options of the benchmarks: `--name value` pairs.
class Options {
 public:
  Options(int argc, char** argv, std::string usage) : argc_(argc), argv_(argv), usage_(std::move(usage)) {}
  // Next option name, or "" at the end.
  std::string next_name() { return ++i_ < argc_ ? argv_[i_] : ""; }
  std::string value() {
    if (i_ + 1 >= argc_) fail(std::string(argv_[i_]) + " needs a value");
    return argv_[++i_];
  }
  int integer() {
    const std::string v = value();
    try {
      std::size_t used = 0;
      const int n = std::stoi(v, &used);
      if (used == v.size()) return n;
    } catch (const std::exception&) {
    }
    fail(std::string(argv_[i_ - 1]) + " expects a whole number, got '" + v + "'");
  }
  [[noreturn]] void fail(const std::string& why) const {
    std::fprintf(stderr, "%s\nusage: %s %s\n", why.c_str(), argv_[0], usage_.c_str());
    std::exit(2);
  }

 private:
  int argc_;
  char** argv_;
  std::string usage_;
  int i_ = 0;
};

}  // namespace hetsim::bench
