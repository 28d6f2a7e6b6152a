// The timeline profiler: valid Trace Event JSON with the expected tracks and
// phases, spans that nest within each thread, device spans inside their host
// enqueue-to-completion window, a summary that agrees with the spans, and a
// timeline PNG that is a real picture of the SVG's size; SVG to PNG errors
// name the file.
#include <cairo.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>

#include "apps/chrome_trace.h"
#include "apps/profile.h"
#include "apps/profile_summary.h"
#include "apps/svg_to_png.h"
#include "host/errors.h"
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

// A PNG read back: its size, and how many of its pixels are not white.
struct PngImage {
  int width = 0, height = 0;
  long long non_white = 0;
};

PngImage read_png(const std::string& path) {
  const std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface(
      cairo_image_surface_create_from_png(path.c_str()), cairo_surface_destroy);
  EXPECT_EQ(cairo_surface_status(surface.get()), CAIRO_STATUS_SUCCESS) << path;
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS) return {};
  PngImage image;
  image.width = cairo_image_surface_get_width(surface.get());
  image.height = cairo_image_surface_get_height(surface.get());
  const unsigned char* data = cairo_image_surface_get_data(surface.get());
  const int stride = cairo_image_surface_get_stride(surface.get());
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      std::uint32_t pixel;  // premultiplied ARGB in native order
      std::memcpy(&pixel, data + std::ptrdiff_t(y) * stride + 4 * x, 4);
      if (pixel != 0xffffffffu) ++image.non_white;
    }
  return image;
}

// What an error says, or "" if none was thrown.
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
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
                              "large-large collision", "large-small collision", "grid_assign", "collide_small_listed", "integrate_small",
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

  // The PNG: listed, of the SVG's size, and drawn (rows, labels and axis,
  // not a white page).
  EXPECT_NE(std::find(files.begin(), files.end(), dir + "/timeline.png"), files.end());
  std::smatch size;
  ASSERT_TRUE(std::regex_search(text, size, std::regex("<svg [^>]*width='([0-9.]+)' height='([0-9.]+)'")));
  const PngImage png = read_png(dir + "/timeline.png");
  EXPECT_EQ(png.width, int(std::ceil(std::stod(size[1]))));
  EXPECT_EQ(png.height, int(std::ceil(std::stod(size[2]))));
  EXPECT_GT(png.non_white, (long long)png.width * png.height / 20) << "the timeline PNG is nearly blank";
}

TEST(Profile, CommandNamesAnOutputFolderItCannotCreate) {
  const std::string file = ::testing::TempDir() + "hetsim_profile_not_a_folder";
  std::ofstream(file) << "a file, not a folder\n";
  ProfileOptions o;
  o.scene_path = std::string(HETSIM_SOURCE_DIR) + "/scenes/settling_column.json";
  o.out_dir = file + "/out";
  o.runs = {{"shared", {Mode::hetero, "", 0, true}}};
  EXPECT_NE(error_of([&] { run_profile(o); }).find("'" + o.out_dir + "'"), std::string::npos);
}

TEST(SvgToPng, WritesAnImageOfTheSvgsSizeWithItsShapesAndText) {
  const std::string path = ::testing::TempDir() + "hetsim_svg_to_png.png";
  std::filesystem::remove(path);
  svg_to_png("<svg xmlns='http://www.w3.org/2000/svg' width='120' height='50' font-family='DejaVu Sans'>"
             "<rect width='100%' height='100%' fill='white'/><rect x='0' y='0' width='10' height='10' fill='#ff0000'/>"
             "<text x='20' y='35' font-size='20'>hetsim</text></svg>",
             path);
  const PngImage png = read_png(path);
  EXPECT_EQ(png.width, 120);
  EXPECT_EQ(png.height, 50);
  EXPECT_GT(png.non_white, 100 + 40) << "the red square and the text";
}

TEST(SvgToPng, AnUnwritablePathIsAnErrorNamingIt) {
  const std::string file = ::testing::TempDir() + "hetsim_svg_to_png_not_a_folder";
  std::ofstream(file) << "a file, not a folder\n";
  const std::string path = file + "/timeline.png";
  const std::string message = error_of([&] {
    svg_to_png("<svg xmlns='http://www.w3.org/2000/svg' width='10' height='10'/>", path);
  });
  EXPECT_NE(message.find("'" + path + "'"), std::string::npos) << message;
}

TEST(SvgToPng, ABadSvgIsAnErrorNamingThePng) {
  const std::string path = ::testing::TempDir() + "hetsim_svg_to_png_bad.png";
  for (const char* svg : {"<svg xmlns='http://www.w3.org/2000/svg' width='10' height='10'>", "not an svg at all"}) {
    const std::string message = error_of([&] { svg_to_png(svg, path); });
    EXPECT_NE(message.find("'" + path + "'"), std::string::npos) << svg << ": " << message;
  }
}

}  // namespace
}  // namespace hetsim
