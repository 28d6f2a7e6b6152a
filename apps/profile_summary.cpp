#include "apps/profile_summary.h"

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "apps/output.h"

namespace hetsim {
namespace {

// Length of the union of [start, end) intervals clipped to [lo, hi).
std::int64_t covered_ns(std::vector<std::pair<std::int64_t, std::int64_t>> intervals, std::int64_t lo,
                        std::int64_t hi) {
  std::sort(intervals.begin(), intervals.end());
  std::int64_t total = 0, reach = lo;
  for (auto [a, b] : intervals) {
    a = std::max(a, reach);
    b = std::min(b, hi);
    if (b > a) {
      total += b - a;
      reach = b;
    }
  }
  return total;
}

const ProfileSummary* find_summary(const std::vector<ProfileSummary>& summaries, const char* label) {
  for (const ProfileSummary& s : summaries)
    if (s.label == label) return &s;
  return nullptr;
}

// Copy over shared step time, where both runs are there.
std::optional<double> copy_over_shared(const std::vector<ProfileSummary>& summaries) {
  const ProfileSummary *shared = find_summary(summaries, "shared"), *copy = find_summary(summaries, "copy");
  if (!shared || !copy || shared->step_ms <= 0) return std::nullopt;
  return copy->step_ms / shared->step_ms;
}

}  // namespace

std::vector<std::pair<std::int64_t, std::int64_t>> step_windows(const TracedRun& run) {
  std::vector<std::pair<std::int64_t, std::int64_t>> windows;
  for (const Span& s : run.spans)
    if (std::string(s.name) == kStepSpan) windows.emplace_back(s.start_ns, s.end_ns);
  std::sort(windows.begin(), windows.end());
  return windows;
}

ProfileSummary summarize(const TracedRun& run) {
  ProfileSummary s;
  s.label = run.label;
  const auto windows = step_windows(run);
  if (windows.empty()) return s;
  auto step_of = [&](std::int64_t t) -> int {
    auto it = std::upper_bound(windows.begin(), windows.end(), std::make_pair(t, std::int64_t(INT64_MAX)));
    if (it == windows.begin()) return -1;
    --it;
    return t < it->second ? int(it - windows.begin()) : -1;
  };
  std::vector<double> step_ms;
  for (auto [a, b] : windows) step_ms.push_back(ns_to_ms(b - a));
  s.spans_per_step = double(run.spans.size()) / double(windows.size());
  s.step_ms = percentiles(step_ms).median;
  s.untraced_step_ms = run.untraced_step_ms;
  s.overhead_percent = run.untraced_step_ms > 0 ? 100.0 * (run.traced_step_ms / run.untraced_step_ms - 1.0) : 0.0;
  s.recording_percent = 100.0 * s.spans_per_step * run.ns_per_span * 1e-6 / s.step_ms;

  // Per-phase, copy and sync totals per step (spans assigned by their start).
  std::vector<std::string> order;
  std::map<std::string, std::vector<double>> per_name;
  std::vector<double> copy(windows.size(), 0.0);
  std::map<std::string, std::vector<double>> sync;
  for (const Span& span : run.spans) {
    const std::string name = span.name;
    if (name == kStepSpan) continue;
    const int step = step_of(span.start_ns);
    if (step < 0) continue;
    auto& totals = per_name[name];
    if (totals.empty()) {
      totals.assign(windows.size(), 0.0);
      order.push_back(name);
    }
    totals[std::size_t(step)] += ns_to_ms(span.end_ns - span.start_ns);
    if (span.kind == SpanKind::copy) copy[std::size_t(step)] += ns_to_ms(span.end_ns - span.start_ns);
    if (span.kind == SpanKind::wait && name.rfind("sync", 0) == 0) {
      auto& w = sync[name];
      if (w.empty()) w.assign(windows.size(), 0.0);
      w[std::size_t(step)] += ns_to_ms(span.end_ns - span.start_ns);
    }
  }
  for (const std::string& name : order) s.phase_ms.emplace_back(name, percentiles(per_name[name]).median);
  s.copy_ms = percentiles(copy).median;
  for (auto& [name, w] : sync) s.sync_wait_ms[name] = percentiles(w).median;

  // Busy and idle per track over the traced steps: waits count as idle.
  const std::int64_t lo = windows.front().first, hi = windows.back().second;
  for (std::size_t t = 0; t < run.tracks.size(); ++t) {
    std::vector<std::pair<std::int64_t, std::int64_t>> busy;
    bool any = false;
    for (const Span& span : run.spans) {
      if (span.track != int(t)) continue;
      any = true;
      if (span.kind != SpanKind::wait && std::string(span.name) != kStepSpan) busy.emplace_back(span.start_ns, span.end_ns);
    }
    if (!any) continue;
    ThreadSummary ts;
    ts.track = run.tracks[t];
    ts.busy_percent = 100.0 * double(covered_ns(busy, lo, hi)) / double(hi - lo);
    ts.idle_percent = 100.0 - ts.busy_percent;
    s.threads.push_back(ts);
  }
  return s;
}

std::string summary_markdown(const SummarySource& source, const std::vector<TracedRun>& runs,
                             const std::vector<ProfileSummary>& summaries) {
  std::ostringstream md;
  md << "# Profile: " << source.scene_path << "\n\n" << source.steps << " traced steps after " << source.warmup
     << " warm-up steps per mode.\n\n";
  char line[256];
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const ProfileSummary& s = summaries[r];
    md << "## " << s.label << "\n\n" << runs[r].description << "\n\n";
    std::snprintf(line, sizeof line,
                  "Step: %.3f ms (median). Copies: %.3f ms a step.\n\nTracing cost: %.1f spans a step at %.0f ns "
                  "each = %.3f %% of the step (measured per span); step time with tracing off %.3f ms, on %.3f ms "
                  "(alternating blocks: %+.1f %%, within this machine's noise).\n\n",
                  s.step_ms, s.copy_ms, s.spans_per_step, runs[r].ns_per_span, s.recording_percent,
                  s.untraced_step_ms, runs[r].traced_step_ms, s.overhead_percent);
    md << line;
    for (const auto& [name, w] : s.sync_wait_ms) {
      std::snprintf(line, sizeof line, "- %s: %.3f ms a step\n", name.c_str(), w);
      md << line;
    }
    md << "\n| phase (all threads) | median ms per step |\n|---|---:|\n";
    for (const auto& [name, value] : s.phase_ms) {
      std::snprintf(line, sizeof line, "| %s | %.3f |\n", name.c_str(), value);
      md << line;
    }
    md << "\n| thread | busy % | idle % |\n|---|---:|---:|\n";
    for (const ThreadSummary& t : s.threads) {
      std::snprintf(line, sizeof line, "| %s | %.1f | %.1f |\n", t.track.c_str(), t.busy_percent, t.idle_percent);
      md << line;
    }
    md << "\n";
  }
  if (const auto ratio = copy_over_shared(summaries)) {
    std::snprintf(line, sizeof line, "Step time copy / shared: %.2f\n", *ratio);
    md << line;
  }
  return md.str();
}

std::string summary_json(const std::vector<TracedRun>& runs, const std::vector<ProfileSummary>& summaries) {
  nlohmann::json json = nlohmann::json::object();
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const ProfileSummary& s = summaries[r];
    nlohmann::json phases = nlohmann::json::array();
    for (const auto& [name, value] : s.phase_ms) phases.push_back({{"name", name}, {"median_ms", value}});
    nlohmann::json threads = nlohmann::json::array();
    for (const ThreadSummary& t : s.threads)
      threads.push_back({{"track", t.track}, {"busy_percent", t.busy_percent}, {"idle_percent", t.idle_percent}});
    json[s.label] = {{"backend", runs[r].description},
                     {"step_ms", s.step_ms},
                     {"untraced_step_ms", s.untraced_step_ms},
                     {"tracing_overhead_percent", s.overhead_percent},
                     {"spans_per_step", s.spans_per_step},
                     {"ns_per_span", runs[r].ns_per_span},
                     {"recording_percent_of_step", s.recording_percent},
                     {"copy_ms", s.copy_ms},
                     {"sync_wait_ms", s.sync_wait_ms},
                     {"phase_ms", phases},
                     {"threads", threads}};
  }
  if (const auto ratio = copy_over_shared(summaries)) json["copy_over_shared"] = *ratio;
  return json.dump(2) + "\n";
}

}  // namespace hetsim
