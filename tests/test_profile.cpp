// The timeline profiler: valid Trace Event JSON with the expected tracks and
// phases, spans that nest within each thread, device spans inside their host
// enqueue-to-completion window, and a summary that agrees with the spans.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "apps/chrome_trace.h"
#include "apps/profile.h"
#include "apps/profile_summary.h"
#include "tests/test_support.h"

namespace hetsim {
namespace {

// One traced run per memory mode, shared by the tests (tracing is global).
const std::vector<TracedRun>& runs() {
  static const std::vector<TracedRun> traced = [] {
    const Scene scene = test::random_scene(51, 4000, 80, true, 0.2f);
    std::vector<TracedRun> r;
    r.push_back(trace_run(scene, {"shared", {Mode::hetero, "", 0, true}}, 2, 8));
    r.push_back(trace_run(scene, {"copy", {Mode::hetero, "", 0, false}}, 2, 8));
    return r;
  }();
  return traced;
}

TEST(Profile, TraceIsValidTraceEventJsonWithTheExpectedTracksAndPhases) {
  for (const TracedRun& run : runs()) {
    const nlohmann::json doc = nlohmann::json::parse(trace_event_json(run));
    ASSERT_TRUE(doc.contains("traceEvents"));
    std::set<std::string> threads, names;
    for (const nlohmann::json& e : doc["traceEvents"]) {
      ASSERT_TRUE(e.contains("ph") && e.contains("pid") && e.contains("name"));
      if (e["ph"] == "M") {
        if (e["name"] == "thread_name") threads.insert(e["args"]["name"].get<std::string>());
        continue;
      }
      ASSERT_EQ(e["ph"], "X");
      ASSERT_TRUE(e["ts"].is_number() && e["dur"].is_number() && e["tid"].is_number());
      EXPECT_GE(e["dur"].get<double>(), 0.0);
      names.insert(e["name"].get<std::string>());
    }
    for (const char* track : {"main", "control", "device queue"}) EXPECT_TRUE(threads.count(track)) << run.label << ": " << track;
    for (const char* phase : {"step", "sync 1: wait for the grid", "sync 2: wait for the small integration",
                              "large-large collision", "large-small collision", "grid_assign", "collide_small", "integrate_small",
                              "wait for the device"})
      EXPECT_TRUE(names.count(phase)) << run.label << ": " << phase;
    if (run.label == "copy") {
      EXPECT_TRUE(names.count("copy the grid to the host"));
      EXPECT_TRUE(names.count("copy the external force to the device"));
    } else {
      EXPECT_TRUE(names.count("map the grid in place (waits for the grid build)"));
    }
  }
}

TEST(Profile, SpansNestWithinEachThreadAndDeviceCommandsNeverOverlap) {
  for (const TracedRun& run : runs()) {
    std::map<int, std::vector<Span>> by_track;
    for (const Span& s : run.spans) by_track[s.track].push_back(s);
    for (auto& [track, spans] : by_track) {
      std::sort(spans.begin(), spans.end(), [](const Span& a, const Span& b) {
        return a.start_ns != b.start_ns ? a.start_ns < b.start_ns : a.end_ns > b.end_ns;  // outer first
      });
      std::vector<const Span*> open;
      for (const Span& s : spans) {
        ASSERT_LE(s.start_ns, s.end_ns);
        while (!open.empty() && open.back()->end_ns <= s.start_ns) open.pop_back();
        if (!open.empty()) {
          ASSERT_LE(s.end_ns, open.back()->end_ns)
              << run.label << ", track " << run.tracks[std::size_t(track)] << ": '" << s.name << "' overlaps '"
              << open.back()->name << "' without nesting";
        }
        if (track == Trace::instance().device_track()) {
          ASSERT_TRUE(open.empty()) << "device commands overlap on an in-order queue: " << s.name;
        }
        open.push_back(&s);
      }
    }
  }
}

TEST(Profile, DeviceSpansFallInsideTheirHostEnqueueToCompletionWindow) {
  for (const TracedRun& run : runs()) {
    int device = 0;
    for (const Span& s : run.spans) {
      if (s.track != Trace::instance().device_track()) continue;
      ++device;
      EXPECT_GE(s.start_ns, s.enqueue_ns) << s.name;
      EXPECT_LE(s.end_ns, s.complete_ns) << s.name;
    }
    EXPECT_GT(device, 8 * 7) << "a step has at least seven device commands";
  }
}

TEST(Profile, SummaryAgreesWithTheSpans) {
  for (const TracedRun& run : runs()) {
    const ProfileSummary s = summarize(run);
    std::vector<double> steps;
    double copy_total = 0.0;
    for (const Span& span : run.spans) {
      if (std::string(span.name) == "step") steps.push_back(double(span.end_ns - span.start_ns) * 1e-6);
      if (span.kind == SpanKind::copy) copy_total += double(span.end_ns - span.start_ns) * 1e-6;
    }
    ASSERT_EQ(steps.size(), 8u);
    std::sort(steps.begin(), steps.end());
    EXPECT_NEAR(s.step_ms, 0.5 * (steps[3] + steps[4]), 1e-9);
    if (run.label == "copy") {
      EXPECT_GT(s.copy_ms, 0.0);
      EXPECT_LE(s.copy_ms, copy_total);
    } else {
      EXPECT_EQ(s.copy_ms, 0.0);
    }
    ASSERT_TRUE(s.sync_wait_ms.count("sync 1: wait for the grid"));
    ASSERT_TRUE(s.sync_wait_ms.count("sync 2: wait for the small integration"));
    for (const ThreadSummary& t : s.threads) {
      EXPECT_GE(t.busy_percent, 0.0);
      EXPECT_LE(t.busy_percent, 100.0 + 1e-9);
      EXPECT_NEAR(t.busy_percent + t.idle_percent, 100.0, 1e-9);
    }
    EXPECT_DOUBLE_EQ(s.spans_per_step, double(run.spans.size()) / 8.0);
  }
}

TEST(Profile, CommandWritesTracesPictureAndSummary) {
  const std::string dir = ::testing::TempDir() + "hetsim_profile";
  std::filesystem::remove_all(dir);
  ProfileOptions o;
  o.scene_path = std::string(HETSIM_SOURCE_DIR) + "/scenes/settling_column.json";
  o.steps = 4;
  o.warmup = 1;
  o.out_dir = dir;
  o.runs = {{"shared", {Mode::hetero, "", 0, true}}, {"copy", {Mode::hetero, "", 0, false}}};
  const std::vector<std::string> files = run_profile(o);
  for (const char* name : {"trace_shared.json", "trace_copy.json", "timeline.svg", "summary.md", "summary.json"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + name)) << name;
  const nlohmann::json summary = nlohmann::json::parse(std::ifstream(dir + "/summary.json"));
  EXPECT_TRUE(summary.contains("shared") && summary.contains("copy") && summary.contains("copy_over_shared"));
  std::ifstream svg(dir + "/timeline.svg");
  const std::string text((std::istreambuf_iterator<char>(svg)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("shared memory"), std::string::npos);
  EXPECT_NE(text.find("device work"), std::string::npos);
}

}  // namespace
}  // namespace hetsim
