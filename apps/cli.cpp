// hetsim: the command-line tool (`hetsim --help`, `hetsim run --help`).
//   hetsim run SCENE [options]      simulate, write the state and a report
//   hetsim profile SCENE [options]  trace the step in several modes
//   hetsim devices                  list the OpenCL devices
// Exit status: 0 ok, 1 bad input or device error, 2 usage, 3 blow-up,
// 4 interrupted (SIGINT or SIGTERM, apps/stop_signal.h).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "apps/checkpoint_file.h"
#include "apps/cli_options.h"
#include "apps/output.h"
#include "apps/profile.h"
#include "apps/stop_signal.h"
#include "apps/timeline.h"
#include "apps/vtk_output.h"
#include "hetsim/checkpoint.h"
#include "hetsim/simulation.h"
#include "host/cl_runtime.h"
#include "host/errors.h"

namespace {

using namespace hetsim;

constexpr int kBlowUpStatus = 3;
// The most worker threads --threads and --pocl-threads take: more than any
// machine this runs on has cores (oneTBB never runs more workers than there
// are), few enough that PoCL can start them (it aborts at 100,000).
constexpr int kMaxThreads = 4096;
// The most steps `hetsim profile` traces: its spans are kept in memory.
constexpr int kMaxProfileSteps = 10000;
// --vtk's period when --every is not given.
constexpr long long kDefaultVtkEvery = 100;

struct RunOptions {
  std::string scene;
  long long steps = 1000;
  SimulationOptions sim;  // hetero by default
  std::optional<std::string> out, report;
  std::optional<std::string> vtk;   // the time series' folder
  std::optional<long long> every;  // its period in steps (kDefaultVtkEvery)
  std::optional<std::string> checkpoint, resume;
  long long checkpoint_every = 0;  // 0: only at the end
  bool quiet = false;
};

// `hetsim run`'s options into `o`; --memory and --pocl-threads land in
// `memory` and `pocl_threads`, applied after parsing.
void add_run_options(CLI::App& run, RunOptions& o, MemoryMode& memory, std::optional<int>& pocl_threads) {
  run.add_option("SCENE", o.scene, "a JSON scene (docs/scenes.md)")->required()->type_name("FILE");
  cli::add_count(run, "--steps", o.steps, "steps to simulate", 0LL);
  cli::add_enum(run, "--mode", o.sim.mode,
                "the execution mode\n"
                "hetero     small particles on the OpenCL device, driven by a control\n"
                "           thread, large ones on the oneTBB pool, concurrently\n"
                "gpu        the small pipeline on the device, large particles on the host\n"
                "cpu        everything on the oneTBB pool\n"
                "reference  the single-threaded host reference");
  cli::add_enum(run, "--memory", memory,
                "the hetero mode's memory\n"
                "shared  zero-copy buffers read and written in place\n"
                "copy    device-only buffers and explicit copies");
  cli::add_enum(run, "--sort", o.sim.sort,
                "Z-order sorting of the small particles on the CPU threads\n"
                "(hetero and cpu modes)\n"
                "incremental  a block transition sort\n"
                "full         std::sort");
  cli::add_count(run, "--threads", o.sim.threads, "oneTBB worker threads; 0: all cores", 0, kMaxThreads)->default_str("0");
  run.add_option_function<int>("--pocl-threads", [&pocl_threads](int n) { pocl_threads = n; },
                               "PoCL's worker threads (sets POCL_MAX_PTHREAD_COUNT)")
      ->type_name("N")
      ->check(cli::whole_number(0, kMaxThreads));
  run.add_option("--device", o.sim.device,
                 "the OpenCL device: an index (hetsim devices), a type (gpu, cpu,\n"
                 "accelerator) or part of a name; default $HETSIM_DEVICE, else the\n"
                 "first GPU, else the first CPU device")
      ->type_name("D");
  run.add_option_function<std::string>("--out", [&o](const std::string& path) { o.out = path; },
                                       "the final (or last good) state: group,id,x,y,vx,vy,radius,angle,angular_velocity")
      ->type_name("FILE.csv");
  run.add_option_function<std::string>("--report", [&o](const std::string& path) { o.report = path; },
                                       "JSON: steps, dt, counts, step_ms, neighbour_list_builds,\n"
                                       "large_list_builds, kinetic_energy, momentum, particles outside,\n"
                                       "status, phase_ms")
      ->type_name("FILE.json");
  run.add_option_function<std::string>("--vtk", [&o](const std::string& dir) { o.vtk = dir; },
                                       "a ParaView time series in DIR (made if missing): the particles,\n"
                                       "bodies and walls as VTK PolyData (.vtp), at step 0, every K\n"
                                       "steps and the last step, listed with their times in .pvd files")
      ->type_name("DIR");
  run.add_option_function<long long>("--every", [&o](long long k) { o.every = k; }, "--vtk's period in steps")
      ->type_name("K")
      ->check(cli::whole_number(1))
      ->default_str(std::to_string(kDefaultVtkEvery));
  run.add_option_function<std::string>("--checkpoint", [&o](const std::string& path) { o.checkpoint = path; },
                                       "the whole state (docs/checkpoint.md), written atomically every\n"
                                       "--checkpoint-every steps, at the end and on SIGINT/SIGTERM")
      ->type_name("FILE");
  cli::add_count(run, "--checkpoint-every", o.checkpoint_every, "steps between checkpoints; 0: only at the end", 0LL);
  run.add_option_function<std::string>("--resume", [&o](const std::string& path) { o.resume = path; },
                                       "continue from a checkpoint of this SCENE (any mode, sort or\n"
                                       "threads) up to step --steps, counted from the run's start")
      ->type_name("FILE");
  run.add_flag("--quiet", o.quiet, "no summary and no progress bar");
}

// --runs: the hetero mode's memory modes (shared, copy), sorted (shared
// with incremental sorting), or an execution mode.
std::optional<ProfileRun> profile_run(const std::string& label) {
  if (label == "shared") return ProfileRun{label, {Mode::hetero, "", 0, true}};
  if (label == "copy") return ProfileRun{label, {Mode::hetero, "", 0, false}};
  if (label == "sorted") return ProfileRun{label, {Mode::hetero, "", 0, true, SortMode::incremental}};
  try {
    return ProfileRun{label, {parse_mode(label), "", 0, true}};
  } catch (const Error&) {
    return std::nullopt;
  }
}

void add_profile_options(CLI::App& profile, ProfileOptions& o, std::vector<std::string>& runs) {
  profile.add_option("SCENE", o.scene_path, "a JSON scene (docs/scenes.md)")->required()->type_name("FILE");
  cli::add_count(profile, "--steps", o.steps, "traced steps", 1, kMaxProfileSteps);
  const CLI::Validator known_run(
      [](std::string& label) -> std::string {
        return profile_run(label) ? ""
                                  : "unknown run '" + cut_for_message(label) +
                                        "' (expected shared, copy, sorted, gpu, cpu or reference)";
      },
      "");
  profile.add_option("--runs", runs,
                     "the runs, comma-separated\n"
                     "shared, copy  the hetero mode's memory modes\n"
                     "sorted        shared, with incremental sorting\n"
                     "gpu, cpu, reference")
      ->type_name("RUN,...")
      ->delimiter(',')
      ->allow_extra_args(false)
      ->check(known_run)
      ->default_str("shared,copy");
  profile.add_option("--window-ms", o.window_ms, "the timeline's width in ms; 0: two median steps")
      ->type_name("W")
      ->check(cli::number_in(0.0, kMaxWindowMs))
      ->capture_default_str();
  profile.add_option("--out", o.out_dir, "the output folder")->type_name("DIR")->capture_default_str();
}

// Drawn at most every 100 ms, so its median (over a fixed-size histogram)
// costs nothing per step.
class ProgressBar {
 public:
  ProgressBar(long long total, bool enabled) : total_(total), enabled_(enabled && isatty(STDERR_FILENO)) {}
  void update(long long done, const DurationHistogram& step_ms) {
    if (!enabled_ || total_ == 0) return;
    const auto now = std::chrono::steady_clock::now();
    if (done != total_ && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    const double ms_per_step = step_ms.quantile(0.5);
    const int width = 30;
    const int filled = int(double(done) / double(total_) * width);
    std::fprintf(stderr, "\r[%.*s%*s] %3d%%  step %lld/%lld  %.2f ms/step", filled,
                 "##############################", width - filled, "", int(100.0 * double(done) / double(total_)), done,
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

// Runs `write` on an output; an error it throws names `flag` too.
template <class Write>
void for_flag(const char* flag, Write&& write) {
  try {
    write();
  } catch (const Error& e) {
    throw Error(std::string(flag) + ": " + e.what());
  }
}

int run(const RunOptions& o) {
  // Before the scene loads and the first step: an output that cannot be
  // written is refused now, not after the run. Until committed, each is a
  // temporary file that an error removes.
  std::optional<OutputFile> out, report;
  if (o.out) for_flag("--out", [&] { out.emplace(*o.out); });
  if (o.report) for_flag("--report", [&] { report.emplace(*o.report); });
  std::optional<VtkSeries> vtk;
  if (o.vtk) for_flag("--vtk", [&] { vtk.emplace(*o.vtk); });
  if (o.checkpoint) for_flag("--checkpoint", [&] { OutputFile{*o.checkpoint}; });  // writable? (dropped unwritten)
  Simulation sim(load_scene(o.scene), o.sim);
  if (o.resume) {
    for_flag("--resume", [&] { resume_from_checkpoint(sim, *o.resume); });
    if (sim.steps_taken() > o.steps)
      throw Error("--resume: " + cut_for_message(*o.resume, kMaxQuotedPath) + " is at step " +
                  std::to_string(sim.steps_taken()) + ", past --steps " + std::to_string(o.steps) +
                  " (--steps counts from the run's start)");
  }
  const auto write_checkpoint = [&] {
    if (o.checkpoint) for_flag("--checkpoint", [&] { write_checkpoint_file(*o.checkpoint, sim); });
  };
  // The state now, unless it is the step written last.
  const auto write_vtk = [&] {
    if (vtk && vtk->last_step() != sim.steps_taken()) for_flag("--vtk", [&] { vtk->write_step(sim); });
  };
  const long long vtk_every = o.every.value_or(kDefaultVtkEvery);
  write_vtk();
  if (!o.quiet) {
    std::fprintf(stderr, "hetsim: %s: %zu small + %zu large particles, dt %.4g s, %lld steps, %s\n",
                 o.scene.c_str(), sim.scene().small.size(), sim.scene().large.size(),
                 double(sim.physics().dt), o.steps, sim.description().c_str());
    if (o.resume) std::fprintf(stderr, "hetsim: resumed from %s at step %lld\n", o.resume->c_str(), sim.steps_taken());
  }
  RunSummary summary;
  summary.scene_path = o.scene;
  summary.steps = sim.steps_taken();
  ProgressBar bar(o.steps, !o.quiet);
  int exit_code = 0;
  install_stop_handlers();
  for (long long s = sim.steps_taken(); s < o.steps; ++s) {
    if (stop_requested()) {  // checked before each step: the last one finished
      std::fprintf(stderr, "\nhetsim: %s: stopping after step %lld\n", stop_signal_name(), sim.steps_taken());
      summary.status = "interrupted";
      exit_code = kInterruptedStatus;
      break;
    }
    const auto start = std::chrono::steady_clock::now();
    try {
      sim.step();
    } catch (const BlowUpError& e) {
      std::fprintf(stderr, "\nhetsim: %s\n", e.what());
      if (o.out) std::fprintf(stderr, "hetsim: the last good state (after step %lld) goes to %s\n", sim.steps_taken(), o.out->c_str());
      summary.status = "blow_up";
      summary.error = e.what();
      exit_code = kBlowUpStatus;
      break;
    }
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (summary.record_step(ms, sim)) warn_outside(s, sim.outside(), sim.scene());
    bar.update(s + 1, summary.step_ms);
    if (sim.steps_taken() % vtk_every == 0) write_vtk();
    if (o.checkpoint_every > 0 && sim.steps_taken() % o.checkpoint_every == 0 && sim.steps_taken() < o.steps)
      write_checkpoint();
  }
  if (exit_code == 0 && stop_requested()) {  // during the last step
    summary.status = "interrupted";
    exit_code = kInterruptedStatus;
  }
  write_checkpoint();
  write_vtk();  // the final (or last good) state, as --out
  if (out) for_flag("--out", [&] {
      write_particles_csv(*out, sim);
      out->commit();
    });
  if (report) for_flag("--report", [&] {
      write_report_json(*report, sim, summary);
      report->commit();
    });
  if (!o.quiet) {
    const Percentiles ms = summary.step_ms.percentiles();
    std::fprintf(stderr, "hetsim: %lld steps, step ms median %.3f (p10 %.3f, p90 %.3f), kinetic energy %.6g J\n",
                 summary.steps, ms.median, ms.p10, ms.p90, sim.kinetic_energy());
    if (vtk)
      std::fprintf(stderr, "hetsim: wrote %lld steps to %s, %.2f ms per step\n", vtk->steps_written(), o.vtk->c_str(),
                   vtk->write_ms() / double(vtk->steps_written()));
  }
  return exit_code;
}

// Two outputs of one run naming the same file, or an output naming the
// scene: a usage error ("" when none).
std::string output_clash(const RunOptions& o) {
  const auto same = [](const std::string& a, const std::string& b) {
    std::error_code ec;
    if (std::filesystem::equivalent(a, b, ec)) return true;  // both exist
    const std::filesystem::path ca = std::filesystem::weakly_canonical(a, ec), cb = std::filesystem::weakly_canonical(b, ec);
    return !ec && ca == cb;
  };
  const std::pair<const char*, const std::optional<std::string>*> outputs[] = {
      {"--out", &o.out}, {"--report", &o.report}, {"--checkpoint", &o.checkpoint}};
  for (std::size_t i = 0; i < std::size(outputs); ++i)
    for (std::size_t j = i + 1; j < std::size(outputs); ++j)
      if (*outputs[i].second && *outputs[j].second && same(**outputs[i].second, **outputs[j].second))
        return std::string(outputs[i].first) + " and " + outputs[j].first + " name the same file '" +
               cut_for_message(**outputs[i].second, kMaxQuotedPath) + "'";
  if (o.checkpoint_every > 0 && !o.checkpoint) return "--checkpoint-every needs --checkpoint FILE";
  for (const auto& [flag, path] : outputs)
    if (*path && same(**path, o.scene))
      return std::string(flag) + ": names the scene file '" + cut_for_message(o.scene, kMaxQuotedPath) + "', which it would overwrite";
  return "";
}

int profile(ProfileOptions o, const std::vector<std::string>& runs) {
  for (const std::string& label : runs) o.runs.push_back(*profile_run(label));  // checked while parsing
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
  CLI::App app("hetsim: a heterogeneous CPU+GPU simulator of mixed-size 2D particles", "hetsim");
  cli::style(app);
  app.require_subcommand(1);
  const std::string exit_status = "Exit status: 0 ok, 1 bad input or device error, 2 usage, 3 blow-up,\n4 interrupted (SIGINT or SIGTERM: the outputs written, then the exit).";
  app.footer(exit_status + "\n'hetsim COMMAND --help' lists a command's options.");

  CLI::App* run_command = app.add_subcommand("run", "simulate SCENE for N steps");
  run_command->footer(exit_status);
  RunOptions run_options;
  MemoryMode memory = MemoryMode::shared;
  std::optional<int> pocl_threads;
  add_run_options(*run_command, run_options, memory, pocl_threads);

  CLI::App* profile_command = app.add_subcommand("profile", "trace SCENE's steps in several modes");
  profile_command->footer("Writes to DIR: trace_RUN.json (Chrome Trace Event, for Perfetto), timeline.svg and\n"
                          ".png (as the paper's Fig. 4: a row per thread, W ms wide), summary.md and\n"
                          "summary.json.\n" + exit_status);
  ProfileOptions profile_options;
  profile_options.out_dir = "profile-out";
  std::vector<std::string> runs = {"shared", "copy"};
  add_profile_options(*profile_command, profile_options, runs);

  CLI::App* devices_command = app.add_subcommand("devices", "list OpenCL platforms and devices");
  devices_command->footer(exit_status);

  if (argc < 2) return cli::usage_error(app, "no command given (expected run, profile or devices)");
  std::vector<const char*> args(argv, argv + argc);
  const std::string command = args[1];
  const auto named = [&command](const CLI::App* sub) { return sub->get_name() == command; };
  if (command == "help") args[1] = "--help";
  else if (command != "-h" && command != "--help" && app.get_subcommands(named).empty())
    return cli::usage_error(app, "unknown command '" + cut_for_message(command) + "' (expected run, profile or devices)");
  if (const std::optional<int> status = cli::parse(app, int(args.size()), args.data())) return *status;
  if (run_command->parsed()) {
    if (const std::string clash = output_clash(run_options); !clash.empty()) return cli::usage_error(app, clash);
    if (run_options.every && !run_options.vtk)
      return cli::usage_error(app, "--every: paces the --vtk time series, and --vtk is not given");
  }
  if (profile_command->parsed()) {
    for (std::size_t i = 0; i < runs.size(); ++i)
      if (std::find(runs.begin(), runs.begin() + std::ptrdiff_t(i), runs[i]) != runs.begin() + std::ptrdiff_t(i))
        return cli::usage_error(app, "--runs: '" + runs[i] + "' is given twice");
  }
  try {
    if (run_command->parsed()) {
      run_options.sim.shared_memory = memory == MemoryMode::shared;
      // Read by PoCL when the platform first loads, which is after this.
      if (pocl_threads) setenv("POCL_MAX_PTHREAD_COUNT", std::to_string(*pocl_threads).c_str(), 1);
      return run(run_options);
    }
    if (profile_command->parsed()) return profile(profile_options, runs);
    if (devices_command->parsed()) return devices();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hetsim: error: %s\n", e.what());
    return 1;
  }
  return cli::kUsageStatus;
}
