#include "apps/profile.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>

#include "apps/chrome_trace.h"
#include "apps/output.h"
#include "apps/profile_summary.h"
#include "apps/svg_to_png.h"
#include "apps/timeline.h"
#include "host/errors.h"

namespace hetsim {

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

namespace {

// run_profile, once the folder exists.
std::vector<std::string> profile_into_folder(const ProfileOptions& options) {
  // Every output opened before the first step (a folder that cannot take
  // them is refused now), each a temporary file until all are committed at
  // the end: a failed run leaves none of them.
  std::map<std::string, OutputFile> outputs;
  std::vector<std::string> names;
  for (const ProfileRun& run : options.runs) names.push_back("trace_" + run.label + ".json");
  for (const char* name : {"timeline.svg", "timeline.png", "summary.json", "summary.md"}) names.push_back(name);
  for (const std::string& name : names)
    if (!outputs.try_emplace(name, options.out_dir + "/" + name).second)
      throw Error("two runs write '" + name + "': each run is given once");
  auto write = [&](const std::string& name, const std::string& text) { outputs.at(name).write(text); };
  const Scene scene = load_scene(options.scene_path);
  std::vector<TracedRun> runs;
  std::vector<ProfileSummary> summaries;
  for (const ProfileRun& run : options.runs) {
    runs.push_back(trace_run(scene, run, options.warmup, options.steps));
    summaries.push_back(summarize(runs.back()));
    write("trace_" + run.label + ".json", trace_event_json(runs.back()));
  }
  const std::string svg = timeline_svg(runs, summaries, options.window_ms);
  write("timeline.svg", svg);
  write_svg_as_png(svg, outputs.at("timeline.png"));
  write("summary.json", summary_json(runs, summaries));
  write("summary.md", summary_markdown({options.scene_path, options.steps, options.warmup}, runs, summaries));
  std::vector<std::string> written;
  for (const std::string& name : names) {
    outputs.at(name).commit();
    written.push_back(outputs.at(name).path());
  }
  return written;
}

}  // namespace

std::vector<std::string> run_profile(const ProfileOptions& options) {
  std::error_code ec;
  const bool created = std::filesystem::create_directories(options.out_dir, ec);
  if (ec) throw Error("--out: cannot create the output folder '" + cut_for_message(options.out_dir, kMaxQuotedPath) + "': " + ec.message());
  try {
    return profile_into_folder(options);
  } catch (...) {
    // A folder this run made goes with it (its temporary files are gone by
    // now, so it is empty; remove() takes only an empty one).
    if (created) std::filesystem::remove(options.out_dir, ec);
    throw;
  }
}

}  // namespace hetsim
