// The benchmark suite (issue 7): scenes x modes x pool thread counts, medians
// of repeated rounds after warm-up, and Box2D 2.4 as the peer, all in one
// run. Writes results.csv, results.json, results.md and plot.png (ms per
// step and particle-steps per second against N) to --out.
//
//   bench_suite [--quick] [--out DIR] [--steps N] [--warmup N] [--repeats N]
//               [--sizes N,N,...] [--device D] [--no-peer]
//   bench_suite --write-scene N FILE
//
// --write-scene: write the wave machine scaled to N small particles as a
// scene file (the JSON the suite times) and exit; bench/lammps/peer.py runs
// it in Hetsim and LAMMPS.
//
// --quick: the wave machine at 10K and 50K, the large-heavy and radius-50
// scenes, pool threads = all cores only, fewer steps (under 2 minutes here).
// The machine is shared and noisy: within a round the configurations run in
// turn, and each reports the median over the rounds of its per-round median.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "apps/output_file.h"
#include "apps/svg_to_png.h"
#include "bench/bench_common.h"
#include "bench/box2d_peer.h"
#include "host/cl_runtime.h"
#include "host/errors.h"
#include "bench/suite_scenes.h"

using namespace hetsim;

namespace {

using bench::kModes;
using bench::ModeChoice;

struct SuiteScene {
  std::string name;
  bool is_wavemachine;  // a point of the N sweep (and the peer's scene)
  Scene scene;
};

struct Row {
  std::string scene;
  std::size_t small = 0, large = 0;
  std::string mode;
  int threads = 0;  // pool threads; 0 = all cores
  Percentiles ms;
  double particle_steps_per_s() const { return double(small + large) / (ms.median * 1e-3); }
  double ns_per_particle_step() const { return ms.median * 1e6 / double(small + large); }
};

struct PeerRow {
  std::string scene;
  std::string stage;  // "landing" (from the lattice) or "settled" (from 1 s of motion)
  float scale;
  std::size_t bodies;
  bench::PeerResult box2d;
  double hetsim_best_ms;      // over the span of Box2D's timed steps (after kBox2dWarmup steps of 1/60 s)
  double from_s, to_s;        // the span
  double hetsim_lattice_ms;   // the same configuration's figure in the sweep, from the lattice
  std::string hetsim_best_mode;
  double hetsim_dt;
  // Box2D's wall time per simulated second over Hetsim's: what a user waits
  // for, where the two steps differ 600-fold.
  double box2d_over_hetsim_per_simulated_second() const {
    return box2d.ms.median / box2d.dt / (hetsim_best_ms / hetsim_dt);
  }
};

std::string label(long long n) {
  return n >= 1000000 && n % 1000000 == 0 ? std::to_string(n / 1000000) + "M" : std::to_string(n / 1000) + "K";
}

// ms per step (left) and particle-steps per second (right) against N, log-log,
// one line per configuration of the wave machine sweep.
// Into the two files, not committed.
void write_plot(const std::vector<Row>& rows, OutputFile& svg_file, OutputFile& png_file) {
  std::map<std::string, std::vector<const Row*>> series;
  for (const Row& r : rows)
    if (r.scene.rfind("wavemachine-", 0) == 0)
      series[r.mode + (r.threads ? " (" + std::to_string(r.threads) + " thr)" : "")].push_back(&r);
  if (series.empty()) return;
  double n_lo = 1e30, n_hi = 0, ms_lo = 1e30, ms_hi = 0, ps_lo = 1e30, ps_hi = 0;
  for (const auto& [name, points] : series)
    for (const Row* r : points) {
      const double n = double(r->small + r->large);
      n_lo = std::min(n_lo, n);
      n_hi = std::max(n_hi, n);
      ms_lo = std::min(ms_lo, r->ms.median);
      ms_hi = std::max(ms_hi, r->ms.median);
      ps_lo = std::min(ps_lo, r->particle_steps_per_s());
      ps_hi = std::max(ps_hi, r->particle_steps_per_s());
    }
  const double W = 460, H = 320, left = 70, top = 40, gap = 90;
  auto lx = [&](double n) { return left + (n_hi > n_lo ? (std::log10(n) - std::log10(n_lo)) / (std::log10(n_hi) - std::log10(n_lo)) : 0.5) * W; };
  auto ly = [&](double v, double lo, double hi) {
    const double a = std::floor(std::log10(lo)), b = std::ceil(std::log10(hi));
    return top + H - (std::log10(v) - a) / std::max(b - a, 1.0) * H;
  };
  const char* colours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"};
  std::ostringstream svg;
  svg << "<svg xmlns='http://www.w3.org/2000/svg' width='" << 2 * W + left * 2 + gap + 190 << "' height='" << H + top + 70
      << "' font-family='DejaVu Sans' font-size='12'><rect width='100%' height='100%' fill='white'/>\n";
  for (int panel = 0; panel < 2; ++panel) {
    const double ox = panel * (W + left + gap);
    const double lo = panel == 0 ? ms_lo : ps_lo, hi = panel == 0 ? ms_hi : ps_hi;
    svg << "<g transform='translate(" << ox << ",0)'>";
    svg << "<text x='" << left << "' y='22' font-size='14'>"
        << (panel == 0 ? "ms per step (median)" : "particle-steps per second") << " against N</text>";
    svg << "<rect x='" << left << "' y='" << top << "' width='" << W << "' height='" << H
        << "' fill='none' stroke='#444'/>";
    for (double e = std::floor(std::log10(lo)); e <= std::ceil(std::log10(hi)); ++e) {
      const double y = ly(std::pow(10.0, e), lo, hi);
      svg << "<line x1='" << left << "' x2='" << left + W << "' y1='" << y << "' y2='" << y << "' stroke='#ddd'/>";
      svg << "<text x='" << left - 6 << "' y='" << y + 4 << "' text-anchor='end'>1e" << int(e) << "</text>";
    }
    std::vector<double> ns;
    for (const auto& [name, points] : series)
      for (const Row* r : points) ns.push_back(double(r->small + r->large));
    std::sort(ns.begin(), ns.end());
    ns.erase(std::unique(ns.begin(), ns.end()), ns.end());
    for (double n : ns)
      svg << "<text x='" << lx(n) << "' y='" << top + H + 16 << "' text-anchor='middle'>" << label((long long)(n / 1.01 + 0.5))
          << "</text>";
    svg << "<text x='" << left + W / 2 << "' y='" << top + H + 34 << "' text-anchor='middle'>N (small + about 1% large)</text>";
    std::size_t k = 0;
    for (const auto& [name, points] : series) {
      const char* colour = colours[k++ % 8];
      svg << "<polyline fill='none' stroke='" << colour << "' stroke-width='2' points='";
      for (const Row* r : points)
        svg << lx(double(r->small + r->large)) << "," << ly(panel == 0 ? r->ms.median : r->particle_steps_per_s(), lo, hi) << " ";
      svg << "'/>";
      for (const Row* r : points)
        svg << "<circle r='3' fill='" << colour << "' cx='" << lx(double(r->small + r->large)) << "' cy='"
            << ly(panel == 0 ? r->ms.median : r->particle_steps_per_s(), lo, hi) << "'/>";
      if (panel == 1)
        svg << "<text x='" << left + W + 12 << "' y='" << top + 14 + 16 * double(k - 1) << "' fill='" << colour << "'>" << name
            << "</text>";
    }
    svg << "</g>\n";
  }
  svg << "</svg>\n";
  svg_file.write(svg.str());
  write_svg_as_png(svg.str(), png_file);
}

// The scene file of `--write-scene`: the same JSON scaled_wavemachine parses,
// checked by parsing it, so a count the scene refuses fails here, not in the
// script that reads the file.
int write_scene(long long small_count, const std::string& path) {
  try {
    if (small_count < 1000) throw Error("--write-scene: N must be at least 1000, not " + std::to_string(small_count));
    const nlohmann::json scene = bench::scaled_wavemachine_json(small_count);
    parse_scene(scene.dump(), bench::scaled_wavemachine_name(small_count));
    OutputFile file(path);
    file.write(scene.dump(1) + "\n");
    file.commit();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_suite: error: %s\n", e.what());
    return 1;
  }
  return 0;
}

// Hetsim over the span of Box2D's timed steps, from `start` (a state of
// `scene`; null: its lattice): kBox2dWarmup steps of 1/60 s on, for
// `box2d_steps` of them. The median of `repeats` rounds' medians.
struct PeerSpan {
  double from_s = 0.0, to_s = 0.0, hetsim_ms = 0.0;
};
PeerSpan hetsim_over_box2d_span(const Scene& scene, const SimulationOptions& options, const SimulationState* start,
                                int box2d_steps, int repeats) {
  Simulation sim(scene, options);
  if (start) sim.restore(*start);
  const double dt = derive_physics(scene).dt;
  const long long warmup_steps = std::llround(bench::kBox2dWarmup * bench::kBox2dDt / dt);
  const int span_steps = int(std::llround(box2d_steps * bench::kBox2dDt / dt));
  for (long long i = 0; i < warmup_steps; ++i) sim.step();
  const SimulationState from = sim.state();
  std::vector<Percentiles> rounds;
  for (int round = 0; round < repeats; ++round)
    rounds.push_back(bench::measure(scene, options, 0, span_steps, &from).ms);
  return {from.time, from.time + double(span_steps) * dt, bench::median_of_rounds(rounds).median};
}

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress shows when piped to a file
  bool quick = false, peer = true;
  std::string out_dir = "bench-results", device;
  std::vector<long long> sizes;
  int steps = -1, warmup = -1, repeats = -1;  // -1: as --quick says
  bench::Options options("bench_suite", "Scenes x modes x pool thread counts, with Box2D 2.4 as the peer; writes\n"
                                        "results.csv, results.json, results.md and plot.png to --out.");
  options.app.add_flag("--quick", quick, "the wave machine at 10K and 50K only, all cores only, fewer steps");
  options.app.add_flag_callback("--no-peer", [&peer] { peer = false; }, "no Box2D peer runs");
  options.text("--out", out_dir, "the output folder", "DIR").device(device);
  options.app
      .add_option("--sizes", sizes,
                  "the wave machine's small-particle counts, comma-separated\n"
                  "(default 10000,50000,200000,1000000; with --quick 10000,50000)")
      ->type_name("N,...")
      ->delimiter(',')
      ->allow_extra_args(false)
      ->check(cli::whole_number(1000));
  options.count("--steps", steps, "timed steps a configuration and round", 1)
      .count("--warmup", warmup, "steps before timing", 0)
      .count("--repeats", repeats, "rounds over all configurations", 1);
  options.app.get_option("--steps")->default_str("30; 15 with --quick");
  options.app.get_option("--warmup")->default_str("5; 3 with --quick");
  options.app.get_option("--repeats")->default_str("3; 2 with --quick");
  std::pair<long long, std::string> scene_to_write{0, ""};
  options.app.add_option("--write-scene", scene_to_write, "write the wave machine of N small particles to FILE and exit")
      ->type_name("N FILE");
  options.parse(argc, argv);
  if (!scene_to_write.second.empty()) return write_scene(scene_to_write.first, scene_to_write.second);
  if (sizes.empty())
    sizes = quick ? std::vector<long long>{10000, 50000} : std::vector<long long>{10000, 50000, 200000, 1000000};
  if (steps < 0) steps = quick ? 15 : 30;
  if (warmup < 0) warmup = quick ? 3 : 5;
  if (repeats < 0) repeats = quick ? 2 : 3;
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  std::vector<int> thread_counts = {0};  // 0: all cores
  if (!quick && cores > 1) thread_counts.insert(thread_counts.begin(), 1);

  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "bench_suite: cannot create '%s': %s\n", out_dir.c_str(), ec.message().c_str());
    return 1;
  }
  // Every output opened before the first run (apps/output_file.h): a folder
  // that cannot take them fails now, not after an hour; each appears only
  // once written whole.
  std::map<std::string, OutputFile> outputs;
  try {
    for (const char* name : {"results.csv", "results.json", "results.md", "plot.svg", "plot.png"})
      outputs.try_emplace(name, out_dir + "/" + name);
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_suite: error: %s\n", e.what());
    return 1;
  }
  const auto suite_start = std::chrono::steady_clock::now();
  std::vector<Row> rows;
  std::vector<PeerRow> peers;
  std::string device_name;
  try {
    device_name = select_device(device).name;
    std::vector<SuiteScene> scenes;
    for (long long n : sizes) scenes.push_back({"wavemachine-" + label(n), true, bench::scaled_wavemachine(n)});
    scenes.push_back({"large-heavy", false, load_scene(std::string(HETSIM_SOURCE_DIR) + "/scenes/large_heavy.json")});
    scenes.push_back({"radius-ratio-50", false, bench::radius_ratio_50_scene()});
    std::printf("bench_suite: %u cores, device %s; %d timed steps after %d warm-up steps, %d rounds%s\n", cores,
                device_name.c_str(), steps, warmup, repeats, quick ? " (quick)" : "");
    for (const SuiteScene& s : scenes) {
      struct Config {
        const ModeChoice* mode;
        int threads;
      };
      std::vector<Config> configs;
      for (const ModeChoice& m : kModes)
        for (int t : m.uses_pool ? thread_counts : std::vector<int>{0}) configs.push_back({&m, t});
      std::vector<std::vector<Percentiles>> per_round(configs.size());
      for (int round = 0; round < repeats; ++round)
        for (std::size_t c = 0; c < configs.size(); ++c)
          per_round[c].push_back(bench::measure(s.scene, {configs[c].mode->mode, device, configs[c].threads,
                                                          configs[c].mode->shared},
                                                warmup, steps)
                                     .ms);
      std::printf("\n%s: %zu small + %zu large\n%-14s %8s %10s %8s %8s %14s %10s\n", s.name.c_str(), s.scene.small.size(),
                  s.scene.large.size(), "mode", "threads", "median ms", "p10", "p90", "particle-st/s", "ns/p-step");
      for (std::size_t c = 0; c < configs.size(); ++c) {
        Row r{s.name, s.scene.small.size(), s.scene.large.size(), configs[c].mode->label, configs[c].threads,
              bench::median_of_rounds(per_round[c])};
        std::printf("%-14s %8s %10.3f %8.3f %8.3f %14.3e %10.1f\n", r.mode.c_str(),
                    r.threads ? std::to_string(r.threads).c_str() : "all", r.ms.median, r.ms.p10, r.ms.p90,
                    r.particle_steps_per_s(), r.ns_per_particle_step());
        rows.push_back(r);
      }
      if (peer && s.is_wavemachine && s.scene.small.size() <= (quick ? 10000u : 50000u)) {
        const std::size_t first_row = rows.size() - configs.size();
        std::size_t best = first_row;
        for (std::size_t r = first_row; r != rows.size(); ++r)
          if (rows[r].ms.median < rows[best].ms.median) best = r;
        const Config& best_config = configs[best - first_row];
        const SimulationOptions best_options{best_config.mode->mode, device, best_config.threads,
                                             best_config.mode->shared};
        const double dt = derive_physics(s.scene).dt;
        // Box2D's timed steps cover 0.05 s to 0.22 s of the motion (0.13 s
        // with --quick), as the grains land; the sweep timed Hetsim from the
        // lattice, its first millisecond, where nothing touches. Per
        // simulated second the two are set side by side over the same span:
        // Hetsim's fastest configuration is timed again over Box2D's. The
        // full run also starts both from the bed Hetsim has settled for 1 s
        // (Box2D from its positions and velocities, the walls' phases
        // advanced), the state a wave machine spends its run in.
        const int box2d_steps = quick ? 5 : 10;
        struct Stage {
          const char* name;
          Scene box2d_scene;
          std::optional<SimulationState> start;
        };
        std::vector<Stage> stages;
        stages.push_back({"landing", s.scene, std::nullopt});
        if (!quick) {
          constexpr double kSettledSeconds = 1.0;
          Simulation settling(s.scene, best_options);
          const long long settle_steps = std::llround(kSettledSeconds / dt);
          for (long long i = 0; i < settle_steps; ++i) settling.step();
          stages.push_back({"settled", settling.scene_now(), settling.state()});
        }
        for (const Stage& stage : stages) {
          const PeerSpan span = hetsim_over_box2d_span(s.scene, best_options, stage.start ? &*stage.start : nullptr,
                                                       box2d_steps, repeats);
          std::printf("%s, %s: over Box2D's timed span, %.3f to %.3f s: %s %.3f ms a step (%.3f from the lattice)\n",
                      s.name.c_str(), stage.name, span.from_s, span.to_s, rows[best].mode.c_str(), span.hetsim_ms,
                      rows[best].ms.median);
          // As is, Box2D takes minutes a step from 50K circles on (60 s
          // here): that case runs at 10K only, and from the lattice only.
          for (float scale : {1.0f, 20.0f}) {
            if (scale == 1.0f && (s.scene.small.size() > 10000u || stage.start)) continue;
            const bench::PeerResult b =
                bench::measure_box2d_peer(stage.box2d_scene, bench::kBox2dWarmup, box2d_steps, scale);
            peers.push_back({s.name, stage.name, scale, b.bodies, b, span.hetsim_ms, span.from_s, span.to_s,
                             rows[best].ms.median, rows[best].mode, dt});
            std::printf("Box2D 2.4 peer (%zu circles%s, dt 1/60 s, 8+3 iterations, continuous collision off): %.3f ms a "
                        "step; per simulated second %.2fx hetsim's fastest over the same span (%s, %.3f ms at dt "
                        "%.3g s)\n",
                        b.bodies, scale == 1.0f ? "" : ", lengths x20", b.ms.median,
                        peers.back().box2d_over_hetsim_per_simulated_second(), rows[best].mode.c_str(), span.hetsim_ms,
                        dt);
          }
        }
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_suite: error: %s\n", e.what());
    return 1;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - suite_start).count();

  // CSV, JSON and Markdown.
  std::ostringstream csv;
  csv << "scene,small,large,mode,threads,median_ms,p10_ms,p90_ms,particle_steps_per_s,ns_per_particle_step\n";
  for (const Row& r : rows)
    csv << r.scene << "," << r.small << "," << r.large << "," << r.mode << "," << (r.threads ? std::to_string(r.threads) : "all")
        << "," << r.ms.median << "," << r.ms.p10 << "," << r.ms.p90 << "," << r.particle_steps_per_s() << ","
        << r.ns_per_particle_step() << "\n";
  nlohmann::json j;
  const std::time_t now = std::time(nullptr);
  char date[32];
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  j["date"] = date;
  j["cores"] = cores;
  j["device"] = device_name;
  j["quick"] = quick;
  j["steps"] = steps;
  j["warmup"] = warmup;
  j["repeats"] = repeats;
  j["seconds"] = seconds;
  for (const Row& r : rows)
    j["rows"].push_back({{"scene", r.scene}, {"small", r.small}, {"large", r.large}, {"mode", r.mode},
                         {"threads", r.threads ? std::to_string(r.threads) : "all"}, {"median_ms", r.ms.median},
                         {"p10_ms", r.ms.p10}, {"p90_ms", r.ms.p90}, {"particle_steps_per_s", r.particle_steps_per_s()},
                         {"ns_per_particle_step", r.ns_per_particle_step()}});
  for (const PeerRow& p : peers)
    j["peer"].push_back({{"scene", p.scene}, {"stage", p.stage}, {"box2d_length_scale", p.scale}, {"box2d_bodies", p.bodies}, {"box2d_ms", p.box2d.ms.median},
                         {"box2d_dt", p.box2d.dt}, {"hetsim_best_mode", p.hetsim_best_mode},
                         {"hetsim_best_ms", p.hetsim_best_ms}, {"hetsim_lattice_ms", p.hetsim_lattice_ms},
                         {"span_from_s", p.from_s}, {"span_to_s", p.to_s},
                         {"hetsim_dt", p.hetsim_dt},
                         {"box2d_over_hetsim_per_step", p.box2d.ms.median / p.hetsim_best_ms},
                         {"box2d_over_hetsim_per_simulated_second", p.box2d_over_hetsim_per_simulated_second()}});
  std::ostringstream md;
  md << "# Benchmark suite\n\n" << date << ", " << cores << " cores, OpenCL device " << device_name << "; " << steps
     << " timed steps after " << warmup << " warm-up steps, median of " << repeats << " rounds"
     << (quick ? " (`--quick`)" : "") << "; the whole run took " << int(seconds + 0.5) << " s.\n\n";
  std::string scene;
  for (const Row& r : rows) {
    if (r.scene != scene) {
      scene = r.scene;
      md << "\n## " << scene << ": " << r.small << " small + " << r.large << " large\n\n"
         << "| mode | pool threads | ms per step (median) | p10 | p90 | particle-steps/s | ns per particle-step |\n"
         << "|---|---|---:|---:|---:|---:|---:|\n";
    }
    char line[256];
    std::snprintf(line, sizeof line, "| %s | %s | %.3f | %.3f | %.3f | %.3g | %.1f |\n", r.mode.c_str(),
                  r.threads ? std::to_string(r.threads).c_str() : "all", r.ms.median, r.ms.p10, r.ms.p90,
                  r.particle_steps_per_s(), r.ns_per_particle_step());
    md << line;
  }
  if (!peers.empty()) {
    md << "\n## Peer: Box2D 2.4\n\nThe same circles as Box2D bodies in the same rocking tank, continuous collision off, "
          "dt = 1/60 s, 8 velocity and 3 position iterations.\n\n"
          "Lengths x20 puts the same motion (gravity scaled alike) into Box2D's working range.\n\n"
          "Both are timed over the same span of the motion, Box2D's timed steps after its "
       << bench::kBox2dWarmup
       << " warm-up steps: Hetsim's fastest configuration of the sweep again over that span (its figure from the "
          "lattice, the sweep's, in brackets). Landing: both from the lattice. Settled: both from the bed Hetsim "
          "has settled for 1 s (Box2D from its positions and velocities).\n\n"
          "| scene | stage | Box2D lengths | bodies | Box2D ms per step | hetsim fastest (mode) | span | ms per step "
          "(from the lattice) | steps per simulated second, Box2D / hetsim | Box2D / hetsim per simulated second |\n"
          "|---|---|---|---:|---:|---|---:|---:|---:|---:|\n";
    for (const PeerRow& p : peers) {
      char line[320];
      std::snprintf(line, sizeof line,
                    "| %s | %s | %s | %zu | %.3f | %s | %.3f-%.3f s | %.3f (%.3f) | %.0f / %.0f | %.2f |\n",
                    p.scene.c_str(), p.stage.c_str(), p.scale == 1.0f ? "as is" : "x20", p.bodies, p.box2d.ms.median,
                    p.hetsim_best_mode.c_str(), p.from_s, p.to_s, p.hetsim_best_ms,
                    p.hetsim_lattice_ms, 1.0 / p.box2d.dt, 1.0 / p.hetsim_dt,
                    p.box2d_over_hetsim_per_simulated_second());
      md << line;
    }
  }
  try {
    outputs.at("results.csv").write(csv.str());
    outputs.at("results.json").write(j.dump(2) + "\n");
    outputs.at("results.md").write(md.str());
    write_plot(rows, outputs.at("plot.svg"), outputs.at("plot.png"));
    for (auto& [name, out] : outputs) out.commit();
    std::printf("\nbench_suite: wrote %s/results.{csv,json,md} and plot.{svg,png} in %.0f s\n", out_dir.c_str(), seconds);
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_suite: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
