// `hetsim profile`: runs a scene in several memory or execution modes with
// tracing on and writes, per mode, a Chrome Trace Event JSON
// (apps/chrome_trace.h); for all modes together, a Fig. 4-like timeline as
// SVG and PNG (apps/timeline.h) and a summary as Markdown and JSON
// (apps/profile_summary.h).
#pragma once

#include <string>
#include <vector>

#include "apps/traced_run.h"
#include "hetsim/simulation.h"

namespace hetsim {

struct ProfileRun {
  std::string label;  // e.g. "shared"
  SimulationOptions options;
};

struct ProfileOptions {
  std::string scene_path;
  int steps = 20;
  int warmup = 5;
  double window_ms = 33.0;  // <= 0: fitted to two median steps
  std::vector<ProfileRun> runs;
  std::string out_dir;
};

// Warm-up steps, alternating untraced and traced blocks (the overhead), the
// traced steps, and the measured cost of one span.
TracedRun trace_run(const Scene& scene, const ProfileRun& run, int warmup, int steps);

// The whole command: returns the files written.
std::vector<std::string> run_profile(const ProfileOptions& options);

}  // namespace hetsim
