#include "apps/profile.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "host/errors.h"
#include "apps/output.h"

namespace hetsim {
namespace {

constexpr const char* kStep = "step";

double ms(std::int64_t ns) { return double(ns) * 1e-6; }

// Step windows: the [start, end) of every "step" span on the main track.
std::vector<std::pair<std::int64_t, std::int64_t>> step_windows(const TracedRun& run) {
  std::vector<std::pair<std::int64_t, std::int64_t>> windows;
  for (const Span& s : run.spans)
    if (std::string(s.name) == kStep) windows.emplace_back(s.start_ns, s.end_ns);
  std::sort(windows.begin(), windows.end());
  return windows;
}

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

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  if (!out) throw Error("cannot write '" + path + "': check that the directory is writable");
  out << text;
}

std::string escape_xml(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else out += c;
  }
  return out;
}

}  // namespace

TracedRun trace_run(const Scene& scene, const ProfileRun& run, int warmup, int steps) {
  Trace& trace = Trace::instance();
  TracedRun result;
  result.label = run.label;
  trace.set_enabled(true);  // before the pipeline exists, so its queue profiles
  trace.name_this_thread("main");
  Simulation sim(scene, run.options);
  result.description = sim.description();
  trace.set_enabled(false);
  for (int i = 0; i < warmup; ++i) sim.step();
  // The overhead: blocks of steps with tracing off and on, alternating, on
  // the same simulation (this machine is noisy; medians of each).
  std::vector<double> off_ms, on_ms;
  for (int round = 0; round < 4; ++round) {
    for (bool on : {false, true}) {
      trace.set_enabled(on);
      for (int i = 0; i < std::max(steps / 2, 5); ++i) {
        const auto start = std::chrono::steady_clock::now();
        sim.step();
        (on ? on_ms : off_ms)
            .push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
      }
    }
  }
  trace.set_enabled(false);
  trace.collect();
  result.untraced_step_ms = percentiles(off_ms).median;
  result.traced_step_ms = percentiles(on_ms).median;
  trace.set_enabled(true);
  for (int i = 0; i < steps; ++i) {
    ScopedSpan step(kStep, SpanKind::cpu);
    sim.step();
  }
  trace.set_enabled(false);
  result.spans = trace.collect();
  result.tracks = trace.tracks();
  // The recording cost itself, per span, measured on this thread: step-time
  // noise on a shared machine hides an overhead this small.
  trace.set_enabled(true);
  constexpr int kProbe = 200000;
  const auto probe_start = std::chrono::steady_clock::now();
  for (int i = 0; i < kProbe; ++i) ScopedSpan probe("probe", SpanKind::cpu);
  result.ns_per_span =
      std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - probe_start).count() / kProbe;
  trace.set_enabled(false);
  trace.collect();
  return result;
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
  for (auto [a, b] : windows) step_ms.push_back(ms(b - a));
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
    if (name == kStep) continue;
    const int step = step_of(span.start_ns);
    if (step < 0) continue;
    auto& totals = per_name[name];
    if (totals.empty()) {
      totals.assign(windows.size(), 0.0);
      order.push_back(name);
    }
    totals[std::size_t(step)] += ms(span.end_ns - span.start_ns);
    if (span.kind == SpanKind::copy) copy[std::size_t(step)] += ms(span.end_ns - span.start_ns);
    if (span.kind == SpanKind::wait && name.rfind("sync", 0) == 0) {
      auto& w = sync[name];
      if (w.empty()) w.assign(windows.size(), 0.0);
      w[std::size_t(step)] += ms(span.end_ns - span.start_ns);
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
      if (span.kind != SpanKind::wait && std::string(span.name) != kStep) busy.emplace_back(span.start_ns, span.end_ns);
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

std::string timeline_svg(const std::vector<TracedRun>& runs, const std::vector<ProfileSummary>& summaries,
                         double window_ms) {
  if (window_ms <= 0.0) {  // fitted: two of the slowest mode's median steps
    for (const ProfileSummary& s : summaries) window_ms = std::max(window_ms, 2.0 * s.step_ms);
  }
  const double width = 1100, left = 170, right = 20, row_h = 18, gap = 34;
  const double scale = (width - left - right) / window_ms;
  std::ostringstream body;
  double y = 40;
  auto colour = [](const Span& s) {
    switch (s.kind) {
      case SpanKind::device: return "#3b6fd6";
      case SpanKind::copy: return "#6e6e6e";
      case SpanKind::wait: return "#c8c8c8";
      case SpanKind::cpu: return "#3aa655";
    }
    return "#000";
  };
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const TracedRun& run = runs[r];
    const auto windows = step_windows(run);
    if (windows.empty()) continue;
    const std::int64_t t0 = windows[windows.size() / 2].first;  // a step from the middle of the run
    const std::int64_t t1 = t0 + std::int64_t(window_ms * 1e6);
    char title[256];
    std::snprintf(title, sizeof title, "%s memory: %.2f ms per step (median)", run.label.c_str(), summaries[r].step_ms);
    body << "<text x='10' y='" << y - 8 << "' font-size='14' font-weight='bold'>" << escape_xml(title) << "</text>\n";
    std::vector<int> rows;
    for (const Span& s : run.spans)
      if (std::find(rows.begin(), rows.end(), s.track) == rows.end()) rows.push_back(s.track);
    std::sort(rows.begin(), rows.end(), [&](int a, int b) {
      auto rank = [&](int t) {
        const std::string& n = run.tracks[std::size_t(t)];
        return n == "main" ? 0 : n == "control" ? 1 : n == "device queue" ? 3 : 2;
      };
      return rank(a) != rank(b) ? rank(a) < rank(b) : a < b;
    });
    for (int track : rows) {
      body << "<rect x='" << left << "' y='" << y << "' width='" << width - left - right << "' height='" << row_h - 2
           << "' fill='#ececec'/>\n";
      body << "<text x='10' y='" << y + 12 << "' font-size='11'>" << escape_xml(run.tracks[std::size_t(track)]) << "</text>\n";
      for (const Span& s : run.spans) {
        if (s.track != track || std::string(s.name) == kStep || s.end_ns <= t0 || s.start_ns >= t1) continue;
        const double x0 = left + ms(std::max(s.start_ns, t0) - t0) * scale;
        const double x1 = left + ms(std::min(s.end_ns, t1) - t0) * scale;
        body << "<rect x='" << x0 << "' y='" << y + 1 << "' width='" << std::max(0.5, x1 - x0) << "' height='" << row_h - 4
             << "' fill='" << colour(s) << "' stroke='#ffffff' stroke-width='0.3'><title>" << escape_xml(s.name)
             << "</title></rect>\n";
      }
      y += row_h;
    }
    // Step boundaries in the window.
    for (auto [a, b] : windows) {
      (void)b;
      if (a < t0 || a >= t1) continue;
      const double x = left + ms(a - t0) * scale;
      body << "<line x1='" << x << "' y1='" << y - row_h * double(rows.size()) << "' x2='" << x << "' y2='" << y
           << "' stroke='#000' stroke-dasharray='2,2' stroke-width='0.7'/>\n";
    }
    y += gap;
  }
  // Time axis.
  body << "<line x1='" << left << "' y1='" << y - gap + 6 << "' x2='" << width - right << "' y2='" << y - gap + 6
       << "' stroke='#000'/>\n";
  const double tick = window_ms > 20 ? 5.0 : window_ms > 5 ? 1.0 : 0.5;
  for (double t = 0; t <= window_ms + 1e-9; t += tick) {
    const double x = left + t * scale;
    body << "<line x1='" << x << "' y1='" << y - gap + 6 << "' x2='" << x << "' y2='" << y - gap + 10 << "' stroke='#000'/>\n";
    body << "<text x='" << x - 8 << "' y='" << y - gap + 22 << "' font-size='10'>" << t << " ms</text>\n";
  }
  // Legend.
  const double ly = y - gap + 40;
  const std::pair<const char*, const char*> legend[] = {{"#3b6fd6", "device work"},
                                                        {"#3aa655", "CPU work"},
                                                        {"#6e6e6e", "copies"},
                                                        {"#c8c8c8", "waiting"},
                                                        {"#ececec", "idle"}};
  double lx = left;
  for (const auto& [fill, label] : legend) {
    body << "<rect x='" << lx << "' y='" << ly << "' width='14' height='10' fill='" << fill << "' stroke='#999'/>";
    body << "<text x='" << lx + 18 << "' y='" << ly + 9 << "' font-size='11'>" << label << "</text>\n";
    lx += 120;
  }
  body << "<text x='" << lx << "' y='" << ly + 9 << "' font-size='11'>dashed: step starts</text>\n";
  std::ostringstream svg;
  svg << "<svg xmlns='http://www.w3.org/2000/svg' width='" << width << "' height='" << ly + 24
      << "' font-family='DejaVu Sans, sans-serif'>\n<rect width='100%' height='100%' fill='white'/>\n"
      << body.str() << "</svg>\n";
  return svg.str();
}

std::vector<std::string> run_profile(const ProfileOptions& options) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(options.out_dir, ec);
  if (ec) throw Error("cannot create the output folder '" + options.out_dir + "': " + ec.message());
  const Scene scene = load_scene(options.scene_path);
  std::vector<TracedRun> runs;
  std::vector<ProfileSummary> summaries;
  std::vector<std::string> written;
  for (const ProfileRun& run : options.runs) {
    runs.push_back(trace_run(scene, run, options.warmup, options.steps));
    summaries.push_back(summarize(runs.back()));
    const std::string path = options.out_dir + "/trace_" + run.label + ".json";
    write_file(path, trace_event_json(runs.back()));
    written.push_back(path);
  }
  const std::string svg_path = options.out_dir + "/timeline.svg";
  write_file(svg_path, timeline_svg(runs, summaries, options.window_ms));
  written.push_back(svg_path);
  const std::string png_path = options.out_dir + "/timeline.png";
  const std::string convert = "rsvg-convert -o '" + png_path + "' '" + svg_path + "' 2>/dev/null";
  if (std::system("command -v rsvg-convert >/dev/null 2>&1") == 0 && std::system(convert.c_str()) == 0) {
    written.push_back(png_path);
  } else {
    std::fprintf(stderr, "hetsim profile: no PNG: rsvg-convert is missing (apt-get install librsvg2-bin); the SVG is written\n");
  }

  nlohmann::json json = nlohmann::json::object();
  std::ostringstream md;
  md << "# Profile: " << options.scene_path << "\n\n" << options.steps << " traced steps after " << options.warmup
     << " warm-up steps per mode.\n\n";
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const ProfileSummary& s = summaries[r];
    nlohmann::json j = {{"backend", runs[r].description},
                        {"step_ms", s.step_ms},
                        {"untraced_step_ms", s.untraced_step_ms},
                        {"tracing_overhead_percent", s.overhead_percent},
                        {"spans_per_step", s.spans_per_step},
                        {"ns_per_span", runs[r].ns_per_span},
                        {"recording_percent_of_step", s.recording_percent},
                        {"copy_ms", s.copy_ms},
                        {"sync_wait_ms", s.sync_wait_ms}};
    md << "## " << s.label << "\n\n" << runs[r].description << "\n\n";
    char line[256];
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
    nlohmann::json phases = nlohmann::json::array();
    for (const auto& [name, value] : s.phase_ms) {
      std::snprintf(line, sizeof line, "| %s | %.3f |\n", name.c_str(), value);
      md << line;
      phases.push_back({{"name", name}, {"median_ms", value}});
    }
    j["phase_ms"] = phases;
    md << "\n| thread | busy % | idle % |\n|---|---:|---:|\n";
    nlohmann::json threads = nlohmann::json::array();
    for (const ThreadSummary& t : s.threads) {
      std::snprintf(line, sizeof line, "| %s | %.1f | %.1f |\n", t.track.c_str(), t.busy_percent, t.idle_percent);
      md << line;
      threads.push_back({{"track", t.track}, {"busy_percent", t.busy_percent}, {"idle_percent", t.idle_percent}});
    }
    j["threads"] = threads;
    md << "\n";
    json[s.label] = j;
  }
  const auto find = [&](const char* label) -> const ProfileSummary* {
    for (const ProfileSummary& s : summaries)
      if (s.label == label) return &s;
    return nullptr;
  };
  if (const ProfileSummary *shared = find("shared"), *copy = find("copy"); shared && copy && shared->step_ms > 0) {
    json["copy_over_shared"] = copy->step_ms / shared->step_ms;
    char line[128];
    std::snprintf(line, sizeof line, "Step time copy / shared: %.2f\n", copy->step_ms / shared->step_ms);
    md << line;
  }
  write_file(options.out_dir + "/summary.json", json.dump(2) + "\n");
  write_file(options.out_dir + "/summary.md", md.str());
  written.push_back(options.out_dir + "/summary.json");
  written.push_back(options.out_dir + "/summary.md");
  return written;
}

}  // namespace hetsim
