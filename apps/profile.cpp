#include "apps/profile.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>

#include "apps/chrome_trace.h"
#include "apps/output.h"
#include "apps/profile_summary.h"
#include "apps/svg_to_png.h"
#include "apps/timeline.h"
#include "host/errors.h"

namespace hetsim {
namespace {

void write_file(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  if (!out) throw Error("cannot write '" + path + "': check that the directory is writable");
  out << text;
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
    ScopedSpan step(kStepSpan, SpanKind::cpu);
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

std::vector<std::string> run_profile(const ProfileOptions& options) {
  std::error_code ec;
  std::filesystem::create_directories(options.out_dir, ec);
  if (ec) throw Error("cannot create the output folder '" + options.out_dir + "': " + ec.message());
  const Scene scene = load_scene(options.scene_path);
  std::vector<TracedRun> runs;
  std::vector<ProfileSummary> summaries;
  std::vector<std::string> written;
  auto write = [&](const std::string& name, const std::string& text) {
    const std::string path = options.out_dir + "/" + name;
    write_file(path, text);
    written.push_back(path);
  };
  for (const ProfileRun& run : options.runs) {
    runs.push_back(trace_run(scene, run, options.warmup, options.steps));
    summaries.push_back(summarize(runs.back()));
    write("trace_" + run.label + ".json", trace_event_json(runs.back()));
  }
  const std::string svg = timeline_svg(runs, summaries, options.window_ms);
  write("timeline.svg", svg);
  const std::string png_path = options.out_dir + "/timeline.png";
  svg_to_png(svg, png_path);
  written.push_back(png_path);
  write("summary.json", summary_json(runs, summaries));
  write("summary.md", summary_markdown({options.scene_path, options.steps, options.warmup}, runs, summaries));
  return written;
}

}  // namespace hetsim
