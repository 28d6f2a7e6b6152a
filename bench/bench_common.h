// Shared by the benchmarks: time a scene's steps in one mode.
#pragma once

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include "apps/cli_options.h"
#include "apps/output.h"
#include "bench/suite_scenes.h"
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
// `warmup` steps, from the scene's start or from `start` (a state of the
// same scene); the final state is read back, so all work is done.
inline Measurement measure(const Scene& scene, const SimulationOptions& options, int warmup, int steps,
                           const SimulationState* start = nullptr) {
  Simulation sim(scene, options);
  if (start) sim.restore(*start);
  for (int i = 0; i < warmup; ++i) sim.step();
  std::vector<double> ms;
  for (int i = 0; i < steps; ++i) {
    const auto began = std::chrono::steady_clock::now();
    sim.step();
    ms.push_back(ms_since(began));
  }
  sim.particles();
  const Percentiles p = percentiles(ms);
  return {sim.description(), p, double(scene.small.size() + scene.large.size()) / (p.median * 1e-3)};
}

// A benchmark's command line, over CLI11 (apps/cli_options.h): the
// benchmark adds its options, then parse() returns, or prints the help
// (--help, exit 0) or a usage error (exit 2) and exits.
class Options {
 public:
  Options(std::string program, std::string description) : app(std::move(description), std::move(program)) {
    cli::style(app);
  }
  template <class T>
  Options& count(const std::string& name, T& value, const std::string& help, T min) {
    cli::add_count(app, name, value, help, min);
    return *this;
  }
  Options& text(const std::string& name, std::string& value, const std::string& help, const std::string& value_name) {
    CLI::Option* option = app.add_option(name, value, help)->type_name(value_name);
    if (!value.empty()) option->capture_default_str();
    return *this;
  }
  Options& device(std::string& value) {
    return text("--device", value, "a device index, type or name part (as hetsim run --device)", "D");
  }
  void parse(int argc, char** argv) {
    if (const std::optional<int> status = cli::parse(app, argc, argv)) std::exit(*status);
  }

  CLI::App app;
};

// A benchmark of one phase of the cpu step times it on the wave machine in
// motion: its bodies removed, after --settle cpu steps, in id order.
struct SettledWavemachine {
  int settle, repeats, small = 0;

  void add_options(Options& options) {
    options.count("--settle", settle, "steps before the state is taken", 0)
        .count("--repeats", repeats, "timed repetitions of each, per case", 1)
        .count("--small", small, "the suite's wave machine scaled to N small particles; 0: scenes/wavemachine.json", 0);
  }
  // `wavemachine_path`: scenes/wavemachine.json, where --small is 0.
  Scene state(const std::string& wavemachine_path) const {
    Scene initial = small > 0 ? scaled_wavemachine(small) : load_scene(wavemachine_path);
    initial.bodies.clear();
    Simulation moving(initial, {Mode::cpu, ""});
    for (int s = 0; s < settle; ++s) moving.step();
    return moving.scene_now();
  }
};

}  // namespace hetsim::bench
