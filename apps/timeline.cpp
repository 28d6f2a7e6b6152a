#include "apps/timeline.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace hetsim {
namespace {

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

std::string timeline_svg(const std::vector<TracedRun>& runs, const std::vector<ProfileSummary>& summaries,
                         double window_ms) {
  if (!(window_ms > 0.0)) {  // fitted: two of the slowest mode's median steps
    window_ms = 0.0;
    for (const ProfileSummary& s : summaries) window_ms = std::max(window_ms, 2.0 * s.step_ms);
  }
  // A width the drawing can hold: positive (steps too short to time), and
  // finite and bounded (the caller's bound is the user's; this keeps the
  // nanosecond window in range).
  window_ms = std::clamp(window_ms, kMinWindowMs, kMaxWindowMs);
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
        if (s.track != track || std::string(s.name) == kStepSpan || s.end_ns <= t0 || s.start_ns >= t1) continue;
        const double x0 = left + ns_to_ms(std::max(s.start_ns, t0) - t0) * scale;
        const double x1 = left + ns_to_ms(std::min(s.end_ns, t1) - t0) * scale;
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
      const double x = left + ns_to_ms(a - t0) * scale;
      body << "<line x1='" << x << "' y1='" << y - row_h * double(rows.size()) << "' x2='" << x << "' y2='" << y
           << "' stroke='#000' stroke-dasharray='2,2' stroke-width='0.7'/>\n";
    }
    y += gap;
  }
  // Time axis.
  body << "<line x1='" << left << "' y1='" << y - gap + 6 << "' x2='" << width - right << "' y2='" << y - gap + 6
       << "' stroke='#000'/>\n";
  // Ticks 1, 2 or 5 times a power of ten ms apart, at most 10 over the
  // window (5 ms over 33 ms), whatever its width.
  double tick = std::pow(10.0, std::floor(std::log10(window_ms / 10.0)));
  for (double factor : {2.0, 5.0, 10.0})
    if (window_ms / tick > 10.0) tick = std::pow(10.0, std::floor(std::log10(window_ms / 10.0))) * factor;
  const int tick_count = int(window_ms / tick + 1e-9);
  for (int i = 0; i <= tick_count; ++i) {
    const double t = i * tick;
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

}  // namespace hetsim
