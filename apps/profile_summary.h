// The statistics of traced runs: per run, the median step, the phases, the
// copies, the synchronisation waits, each thread's busy and idle time and
// the cost of tracing; written as Markdown and JSON.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "apps/traced_run.h"

namespace hetsim {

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

// The [start, end) of every step span, in time order.
std::vector<std::pair<std::int64_t, std::int64_t>> step_windows(const TracedRun& run);

ProfileSummary summarize(const TracedRun& run);

// What the summaries were taken from, for the Markdown's heading.
struct SummarySource {
  std::string scene_path;
  int steps = 0;
  int warmup = 0;
};

// summary.md and summary.json: one section per run, in the runs' order, and
// the copy/shared step-time ratio where both runs are there.
std::string summary_markdown(const SummarySource& source, const std::vector<TracedRun>& runs,
                             const std::vector<ProfileSummary>& summaries);
std::string summary_json(const std::vector<TracedRun>& runs, const std::vector<ProfileSummary>& summaries);

}  // namespace hetsim
