// Execution-mode benchmark (issue 3): ms per step (median), and the wall
// seconds per simulated second it makes at the scene's dt, of hetero-shared,
// hetero-copy, gpu, cpu and reference on the wavemachine (50,000 small + 512
// large) and on a large-heavy scene (50,000 small + 5,000 large of radius
// 2-30x), all in one run, with the ratios.
//
// The machine is shared and noisy: the modes are measured in turn, the
// whole round repeated (--repeats, default 3), and each mode reports the
// median over the rounds of its per-round median.
//
//   bench_modes [--steps N] [--warmup N] [--repeats N] [--threads N] [--device D] [--csv FILE]
//               [--modes LABEL,...] [--scene FILE ...]
//
// --modes keeps the listed modes only (labels as printed: hetero-shared,
// hetero-copy, gpu, cpu, reference), for scenes too large for them all.
#include <algorithm>
#include <cstdio>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "apps/output_file.h"
#include "bench/bench_common.h"
#include "host/physics.h"

using namespace hetsim;

using bench::kModes;

int main(int argc, char** argv) {
  std::vector<std::string> scenes, only_modes;
  std::string device, csv;
  int steps = 60, warmup = 10, threads = 0, repeats = 3;
  bench::Options options("bench_modes", "ms per step of every execution and memory mode on the same scenes, in one run");
  options.count("--steps", steps, "timed steps a mode and round", 1)
      .count("--warmup", warmup, "steps before timing", 0)
      .count("--repeats", repeats, "rounds over all modes", 1)
      .count("--threads", threads, "oneTBB worker threads; 0: all cores", 0)
      .device(device)
      .text("--csv", csv, "also write the results as CSV", "FILE");
  options.app
      .add_option("--scene", scenes,
                  "a scene to time (repeat for more)\n"
                  "(default scenes/wavemachine.json and scenes/large_heavy.json)")
      ->type_name("FILE")
      ->allow_extra_args(false);
  std::vector<std::string> labels;
  for (const bench::ModeChoice& m : kModes) labels.push_back(m.label);
  options.app.add_option("--modes", only_modes, "only these modes (comma-separated labels)")
      ->delimiter(',')
      ->check(CLI::IsMember(labels))
      ->type_name("LABEL,...");
  options.parse(argc, argv);
  const std::string kSkipped = "skipped (not in --modes)";
  auto wanted = [&](const bench::ModeChoice& m) {
    return only_modes.empty() || std::find(only_modes.begin(), only_modes.end(), m.label) != only_modes.end();
  };
  if (scenes.empty())
    scenes = {std::string(HETSIM_SOURCE_DIR) + "/scenes/wavemachine.json",
              std::string(HETSIM_SOURCE_DIR) + "/scenes/large_heavy.json"};
  // The CSV: opened before the first run, written whole at the end
  // (apps/output_file.h).
  std::optional<OutputFile> csv_file;
  std::ostringstream out;
  out << "scene,mode,median_ms,p10_ms,p90_ms,ratio_to_reference,wall_s_per_simulated_s\n";
  try {
    if (!csv.empty()) csv_file.emplace(csv);
    for (const std::string& path : scenes) {
      const Scene scene = load_scene(path);
      // What a user waits for: wall seconds per simulated second, at the
      // scene's step.
      const double dt = derive_physics(scene).dt;
      std::printf("\n%s: %zu small + %zu large, dt %.3g s, %d timed steps after %d warm-up steps, %d rounds, threads %s\n",
                  path.c_str(), scene.small.size(), scene.large.size(), dt, steps, warmup, repeats,
                  threads > 0 ? std::to_string(threads).c_str() : "all");
      const std::size_t modes = std::size(kModes);
      // A mode that refuses the scene (a fluid has no device step yet) is
      // reported as such; it says why when it is constructed.
      std::vector<std::string> refused(modes);
      for (std::size_t k = 0; k < modes; ++k) try {
          if (!wanted(kModes[k])) {
            refused[k] = kSkipped;
            continue;
          }
          Simulation probe(scene, {kModes[k].mode, device, threads, kModes[k].shared});
        } catch (const BlowUpError&) {
          throw;
        } catch (const Error& e) {
          refused[k] = e.what();
        }
      std::vector<std::vector<Percentiles>> rounds(modes);
      for (int round = 0; round < repeats; ++round)
        for (std::size_t k = 0; k < modes; ++k)
          if (refused[k].empty())
            rounds[k].push_back(
                bench::measure(scene, {kModes[k].mode, device, threads, kModes[k].shared}, warmup, steps).ms);
      std::vector<bench::Measurement> results;
      for (std::size_t k = 0; k < modes; ++k)
        results.push_back({kModes[k].label, refused[k].empty() ? bench::median_of_rounds(rounds[k]) : Percentiles{}, 0.0});
      const double reference_ms = results.back().ms.median, shared_ms = results.front().ms.median;
      std::printf("%-14s %10s %8s %8s %14s %16s %12s\n", "mode", "median ms", "p10", "p90", "reference / x",
                  "x / hetero-shared", "wall s/sim s");
      for (std::size_t k = 0; k < results.size(); ++k) {
        if (!refused[k].empty()) {
          std::printf("%-14s %10s   %s%s\n", kModes[k].label, "-", refused[k] == kSkipped ? "" : "refused: ",
                      refused[k].c_str());
          continue;
        }
        const bench::Measurement& r = results[k];
        const double wall_per_simulated = r.ms.median * 1e-3 / dt;
        char to_shared[32] = "-", to_reference[32] = "-";
        if (refused.front().empty()) std::snprintf(to_shared, sizeof to_shared, "%.2f", r.ms.median / shared_ms);
        if (refused.back().empty()) std::snprintf(to_reference, sizeof to_reference, "%.2f", reference_ms / r.ms.median);
        std::printf("%-14s %10.3f %8.3f %8.3f %14s %16s %12.2f\n", kModes[k].label, r.ms.median, r.ms.p10, r.ms.p90,
                    to_reference, to_shared, wall_per_simulated);
        out << path << "," << kModes[k].label << "," << r.ms.median << "," << r.ms.p10 << "," << r.ms.p90 << ","
            << (refused.back().empty() ? std::to_string(reference_ms / r.ms.median) : "") << "," << wall_per_simulated
            << "\n";
      }
    }
    if (csv_file) {
      csv_file->write(out.str());
      csv_file->commit();
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_modes: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
