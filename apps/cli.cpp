// hetsim: the command-line tool.
//   hetsim run SCENE [--steps N] [--mode gpu|reference] [--device D] [--out FILE.csv] [--report FILE.json]
//   hetsim devices
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "host/cl_runtime.h"
#include "host/errors.h"
#include "apps/output.h"
#include "apps/profile.h"
#include "hetsim/simulation.h"

namespace {

using namespace hetsim;

constexpr const char* kUsage =
    "usage:\n"
    "  hetsim run SCENE [--steps N] [--mode hetero|gpu|cpu|reference] [--memory shared|copy]\n"
    "                   [--sort off|incremental|full] [--threads N] [--pocl-threads N] [--device D]\n"
    "                   [--out FILE.csv] [--report FILE.json] [--quiet]\n"
    "  hetsim profile SCENE [--steps N] [--runs shared,copy,...] [--window-ms W] [--out DIR]\n"
    "  hetsim devices\n"
    "\n"
    "run      simulate SCENE (a JSON file, see docs/scenes.md) for N steps (default 1000)\n"
    "         --mode hetero     small particles on the OpenCL device, driven by a control\n"
    "                           thread, large ones on the oneTBB pool, concurrently (default)\n"
    "         --mode gpu        the small pipeline on the device, large particles on the host\n"
    "         --mode cpu        everything on the oneTBB pool\n"
    "         --mode reference  the single-threaded host reference\n"
    "         --memory shared   hetero: zero-copy buffers read and written in place (default)\n"
    "         --memory copy     hetero: device-only buffers and explicit copies\n"
    "         --sort S          Z-order sorting of small particles on the CPU threads, hetero and\n"
    "                           cpu modes: off (default), incremental (block transition sort), full\n"
    "         --threads N       oneTBB worker threads (default: all cores)\n"
    "         --pocl-threads N  PoCL's worker threads (sets POCL_MAX_PTHREAD_COUNT)\n"
    "         --device D        device index, type (gpu/cpu) or name part; default $HETSIM_DEVICE,\n"
    "                           else the first GPU, else the first CPU device\n"
    "         --out FILE.csv    final (or last good) state: group,id,x,y,vx,vy,radius\n"
    "         --report FILE.json  steps, dt, counts, step_ms, kinetic_energy, momentum\n"
    "profile  trace SCENE in each run (default shared,copy: the hetero mode's memory modes;\n"
    "         also gpu, cpu, reference, sorted) for N steps (default 20) and write to DIR\n"
    "         (default profile-out): trace_RUN.json (Chrome Trace Event, for Perfetto),\n"
    "         timeline.svg/.png (Fig. 4: a row per thread, W ms wide, default 33, 0 = fitted),\n"
    "         summary.md and summary.json\n"
    "devices  list OpenCL platforms and devices\n"
    "\n"
    "exit status: 0 ok, 1 bad input or device error, 2 usage, 3 blow-up\n";

struct UsageError : Error {
  using Error::Error;
};

struct RunOptions {
  std::string scene;
  long long steps = 1000;
  SimulationOptions sim;  // hetero by default
  std::optional<std::string> out, report;
  bool quiet = false;
};

long long parse_count(const std::string& flag, const std::string& text) {
  std::size_t used = 0;
  long long value = -1;
  try {
    value = std::stoll(text, &used);
  } catch (const std::exception&) {
  }
  if (used != text.size() || value < 0) throw UsageError(flag + " expects a whole number >= 0, got '" + text + "'");
  return value;
}

RunOptions parse_run(const std::vector<std::string>& args) {
  RunOptions o;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> const std::string& {
      if (i + 1 >= args.size()) throw UsageError(a + " needs a value");
      return args[++i];
    };
    if (a == "--steps") o.steps = parse_count(a, value());
    else if (a == "--mode") {
      try {
        o.sim.mode = parse_mode(value());
      } catch (const Error& e) {
        throw UsageError(e.what());
      }
    } else if (a == "--device") o.sim.device = value();
    else if (a == "--memory") {
      const std::string m = value();
      if (m != "shared" && m != "copy") throw UsageError("--memory expects shared or copy, got '" + m + "'");
      o.sim.shared_memory = m == "shared";
    } else if (a == "--sort") {
      const std::string m = value();
      if (m == "off") o.sim.sort = SortMode::off;
      else if (m == "incremental") o.sim.sort = SortMode::incremental;
      else if (m == "full") o.sim.sort = SortMode::full;
      else throw UsageError("--sort expects off, incremental or full, got '" + m + "'");
    } else if (a == "--threads") o.sim.threads = int(parse_count(a, value()));
    else if (a == "--pocl-threads") {
      // Read by PoCL when the platform first loads, which is after this.
      setenv("POCL_MAX_PTHREAD_COUNT", std::to_string(parse_count(a, value())).c_str(), 1);
    }
    else if (a == "--out") o.out = value();
    else if (a == "--report") o.report = value();
    else if (a == "--quiet") o.quiet = true;
    else if (!a.empty() && a[0] == '-') throw UsageError("unknown option '" + a + "'");
    else if (o.scene.empty()) o.scene = a;
    else throw UsageError("unexpected argument '" + a + "' (one scene per run)");
  }
  if (o.scene.empty()) throw UsageError("run needs a SCENE file");
  return o;
}

class ProgressBar {
 public:
  ProgressBar(long long total, bool enabled) : total_(total), enabled_(enabled && isatty(STDERR_FILENO)) {}
  void update(long long done, double ms_per_step) {
    if (!enabled_ || total_ == 0) return;
    const auto now = std::chrono::steady_clock::now();
    if (done != total_ && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    const int width = 30;
    const int filled = int(double(done) / double(total_) * width);
    std::fprintf(stderr, "\r[%.*s%*s] %3d%%  step %lld/%lld  %.2f ms/step", filled,
                 "##############################", width - filled, "", int(100 * done / total_), done,
                 total_, ms_per_step);
    if (done == total_) std::fputc('\n', stderr);
  }

 private:
  long long total_;
  bool enabled_;
  std::chrono::steady_clock::time_point last_{};
};

void warn_outside(long long step, const OutsideReport& o, const Scene& scene) {
  std::fprintf(stderr,
               "warning: step %lld: particles outside the domain (%d small%s, %d large%s); they no "
               "longer collide with small particles. Enlarge 'domain' in %s if they should stay.\n",
               step, o.small_count,
               o.first_small_id >= 0 ? (", first id " + std::to_string(o.first_small_id)).c_str() : "",
               o.large_count,
               o.first_large_id >= 0 ? (", first id " + std::to_string(o.first_large_id)).c_str() : "",
               scene.source.c_str());
}

int run(const RunOptions& o) {
  Simulation sim(load_scene(o.scene), o.sim);
  if (!o.quiet) {
    std::fprintf(stderr, "hetsim: %s: %zu small + %zu large particles, dt %.4g s, %lld steps, %s\n",
                 o.scene.c_str(), sim.scene().small.size(), sim.scene().large.size(),
                 double(sim.physics().dt), o.steps, sim.description().c_str());
  }
  RunSummary summary;
  summary.scene_path = o.scene;
  summary.step_ms.reserve(std::size_t(o.steps));
  ProgressBar bar(o.steps, !o.quiet);
  int exit_code = 0;
  for (long long s = 0; s < o.steps; ++s) {
    const auto start = std::chrono::steady_clock::now();
    try {
      sim.step();
    } catch (const BlowUpError& e) {
      std::fprintf(stderr, "\nhetsim: %s\n", e.what());
      if (o.out) std::fprintf(stderr, "hetsim: the last good state (after step %lld) goes to %s\n", sim.steps_taken(), o.out->c_str());
      summary.status = "blow_up";
      summary.error = e.what();
      exit_code = 3;
      break;
    }
    summary.step_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    summary.steps = sim.steps_taken();
    summary.add_phases(sim.last_profile());
    const OutsideReport outside = sim.outside();
    if ((outside.small_count > 0 || outside.large_count > 0) && summary.outside_first_step < 0) {
      summary.outside_first_step = s;
      warn_outside(s, outside, sim.scene());
    }
    summary.outside_max.small_count = std::max(summary.outside_max.small_count, outside.small_count);
    summary.outside_max.large_count = std::max(summary.outside_max.large_count, outside.large_count);
    bar.update(s + 1, percentiles(summary.step_ms).median);
  }
  if (o.out) write_particles_csv(*o.out, sim);
  if (o.report) write_report_json(*o.report, sim, summary);
  if (!o.quiet) {
    const Percentiles ms = percentiles(summary.step_ms);
    std::fprintf(stderr, "hetsim: %lld steps, step ms median %.3f (p10 %.3f, p90 %.3f), kinetic energy %.6g J\n",
                 summary.steps, ms.median, ms.p10, ms.p90, sim.kinetic_energy());
  }
  return exit_code;
}

ProfileRun profile_run(const std::string& label) {
  if (label == "shared") return {label, {Mode::hetero, "", 0, true}};
  if (label == "copy") return {label, {Mode::hetero, "", 0, false}};
  if (label == "sorted") return {label, {Mode::hetero, "", 0, true, SortMode::incremental}};
  try {
    return {label, {parse_mode(label), "", 0, true}};
  } catch (const Error&) {
    throw UsageError("--runs: unknown run '" + label + "' (expected shared, copy, sorted, gpu, cpu or reference)");
  }
}

int profile(const std::vector<std::string>& args) {
  ProfileOptions o;
  o.out_dir = "profile-out";
  std::string runs = "shared,copy";
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> const std::string& {
      if (i + 1 >= args.size()) throw UsageError(a + " needs a value");
      return args[++i];
    };
    if (a == "--steps") o.steps = int(parse_count(a, value()));
    else if (a == "--runs") runs = value();
    else if (a == "--out") o.out_dir = value();
    else if (a == "--window-ms") {
      const std::string w = value();
      char* end = nullptr;
      o.window_ms = std::strtod(w.c_str(), &end);
      if (end == w.c_str() || *end || !(o.window_ms >= 0.0)) throw UsageError("--window-ms expects a number >= 0, got '" + w + "'");
    } else if (!a.empty() && a[0] == '-') throw UsageError("unknown option '" + a + "'");
    else if (o.scene_path.empty()) o.scene_path = a;
    else throw UsageError("unexpected argument '" + a + "'");
  }
  if (o.scene_path.empty()) throw UsageError("profile needs a SCENE file");
  if (o.steps < 1) throw UsageError("--steps must be at least 1 for a profile");
  std::stringstream list(runs);
  for (std::string label; std::getline(list, label, ',');) o.runs.push_back(profile_run(label));
  for (const std::string& path : run_profile(o)) std::printf("wrote %s\n", path.c_str());
  return 0;
}

int devices() {
  for (const DeviceInfo& d : list_devices()) {
    std::printf("%d: %s\n   platform: %s\n   type: %s, compute units: %u, %s\n", d.index, d.name.c_str(),
                d.platform.c_str(), d.type.c_str(), d.compute_units, d.opencl_c_version.c_str());
    std::printf("   memory: %.0f MiB (largest allocation %.0f MiB), unified with host: %s, SVM: %s\n",
                double(d.global_memory) / 1048576.0, double(d.max_allocation) / 1048576.0,
                d.unified_memory ? "yes" : "no", d.svm.c_str());
    std::printf("   correctly rounded sqrt/divide: %s\n", d.correctly_rounded_sqrt ? "yes" : "no");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  try {
    if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
      std::fputs(kUsage, args.empty() ? stderr : stdout);
      return args.empty() ? 2 : 0;
    }
    const std::string command = args[0];
    args.erase(args.begin());
    if (command == "run") return run(parse_run(args));
    if (command == "devices") return devices();
    if (command == "profile") return profile(args);
    throw UsageError("unknown command '" + command + "'");
  } catch (const UsageError& e) {
    std::fprintf(stderr, "hetsim: %s\n\n%s", e.what(), kUsage);
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hetsim: error: %s\n", e.what());
    return 1;
  }
}
