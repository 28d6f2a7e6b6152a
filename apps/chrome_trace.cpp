#include "apps/chrome_trace.h"

#include <algorithm>
#include <nlohmann/json.hpp>

namespace hetsim {

std::string trace_event_json(const TracedRun& run) {
  nlohmann::json events = nlohmann::json::array();
  std::int64_t t0 = INT64_MAX;
  for (const Span& s : run.spans) t0 = std::min(t0, s.start_ns);
  events.push_back({{"name", "process_name"}, {"ph", "M"}, {"pid", 1}, {"args", {{"name", "hetsim " + run.label}}}});
  std::vector<bool> used(run.tracks.size(), false);
  for (const Span& s : run.spans) used[std::size_t(s.track)] = true;
  for (std::size_t t = 0; t < run.tracks.size(); ++t)
    if (used[t])
      events.push_back({{"name", "thread_name"}, {"ph", "M"}, {"pid", 1}, {"tid", int(t)}, {"args", {{"name", run.tracks[t]}}}});
  for (const Span& s : run.spans) {
    nlohmann::json e = {{"name", s.name},          {"cat", span_kind_name(s.kind)},
                        {"ph", "X"},               {"pid", 1},
                        {"tid", s.track},          {"ts", double(s.start_ns - t0) * 1e-3},
                        {"dur", double(s.end_ns - s.start_ns) * 1e-3}};
    if (s.enqueue_ns != 0)  // a device-queue command
      e["args"] = {{"enqueued_us", double(s.enqueue_ns - t0) * 1e-3}, {"completion_seen_us", double(s.complete_ns - t0) * 1e-3}};
    events.push_back(e);
  }
  nlohmann::json doc = {{"traceEvents", events},
                        {"displayTimeUnit", "ms"},
                        {"otherData", {{"mode", run.label}, {"backend", run.description}}}};
  return doc.dump(1);
}

}  // namespace hetsim
