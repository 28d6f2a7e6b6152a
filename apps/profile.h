// `hetsim profile`: runs a scene in several memory or execution modes with
// tracing on and writes, per mode, a Chrome Trace Event JSON; for all modes
// together, a Fig. 4-like timeline (SVG and PNG) and a summary (Markdown and
// JSON).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "hetsim/simulation.h"
#include "host/trace.h"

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

// One traced run: its spans, its tracks, and the step spans' indices.
struct TracedRun {
  std::string label;
  std::string description;
  std::vector<std::string> tracks;
  std::vector<Span> spans;
  double untraced_step_ms = 0.0;  // median of steps with tracing off...
  double traced_step_ms = 0.0;    // ...and on, alternating blocks on the same simulation
  double ns_per_span = 0.0;       // measured cost of recording one span
};

struct ThreadSummary {
  std::string track;
  double busy_percent = 0.0;  // time in non-wait spans, over the traced steps
  double idle_percent = 0.0;
};

struct ProfileSummary {
  std::string label;
  double step_ms = 0.0;      // median of the "step" spans
  double untraced_step_ms = 0.0;
  double overhead_percent = 0.0;   // from the alternating blocks (noisy)
  double spans_per_step = 0.0;
  double recording_percent = 0.0;  // spans a step x cost a span / step time
  double copy_ms = 0.0;      // median per step, copy spans
  std::map<std::string, double> sync_wait_ms;  // median per step of each "sync ..." wait
  std::vector<std::pair<std::string, double>> phase_ms;  // median per step, all threads
  std::vector<ThreadSummary> threads;
};

TracedRun trace_run(const Scene& scene, const ProfileRun& run, int warmup, int steps);
ProfileSummary summarize(const TracedRun& run);
std::string trace_event_json(const TracedRun& run);
std::string timeline_svg(const std::vector<TracedRun>& runs, const std::vector<ProfileSummary>& summaries,
                         double window_ms);

// The whole command: returns the files written.
std::vector<std::string> run_profile(const ProfileOptions& options);

}  // namespace hetsim
