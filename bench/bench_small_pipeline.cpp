// Small-particle pipeline benchmark: the wavemachine's small particles
// (large particles removed) stepped through the OpenCL pipeline and through
// the reference in the same run. Prints ms per step (median of the timed
// steps), particle-steps per second and the ratio.
//
//   bench_small_pipeline [--scene FILE] [--steps N] [--warmup N] [--device D] [--csv FILE]
#include <algorithm>
#include <cstdio>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "host/cl_small_pipeline.h"
#include "bench/bench_common.h"
#include "apps/output.h"
#include "apps/output_file.h"
#include "host/physics.h"
#include "host/reference.h"
#include "hetsim/simulation.h"

using namespace hetsim;

namespace {

// Median device time of each kernel of the small pipeline over `steps` steps,
// from OpenCL profiling events.
void print_kernel_breakdown(const Scene& scene, const std::string& device_selector, int warmup, int steps) {
  const PhysicsParams physics = derive_physics(scene);
  const hs_grid grid = make_small_grid(scene);
  const std::vector<hs_wall> walls = walls_at(scene, 0.0);
  ClSmallPipeline pipeline(select_device(device_selector), grid, scene.small.size(), walls.size(), true);
  pipeline.upload(initial_small_state(scene));
  std::map<std::string, std::vector<double>> per_kernel;
  std::vector<std::string> order;
  for (int s = 0; s < warmup + steps; ++s) {
    pipeline.set_walls(walls_at(scene, double(s) * physics.dt));
    pipeline.set_params(small_params(physics, grid, int(scene.small.size()), int(walls.size())));
    pipeline.build_grid();
    pipeline.collide();
    pipeline.integrate();
    int outside = 0, first = -1;
    pipeline.finish(outside, first);
    pipeline.commit();
    std::map<std::string, double> step_total;  // kernels launched more than once per step add up
    for (const LaunchLog::Timing& t : pipeline.launch_log().collect()) {
      if (std::find(order.begin(), order.end(), t.name) == order.end()) order.push_back(t.name);
      step_total[t.name] += t.ms;
    }
    // A kernel a step leaves out (the lists' build between rebuilds) counts 0 there.
    if (s >= warmup)
      for (const std::string& name : order) per_kernel[name].push_back(step_total[name]);
  }
  std::printf("\ndevice time per kernel (median over %d steps, profiling events; the lists' build is rebuilt "
              "%lld times in all):\n", steps, pipeline.list_builds());
  double total = 0.0;
  for (const std::string& name : order) {
    const double median = percentiles(per_kernel[name]).median;
    total += median;
    std::printf("  %-20s %8.3f ms\n", name.c_str(), median);
  }
  std::printf("  %-20s %8.3f ms\n", "sum", total);
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_path = std::string(HETSIM_SOURCE_DIR) + "/scenes/wavemachine.json";
  std::string device, csv;
  int steps = 200, warmup = 20;
  bench::Options options("bench_small_pipeline", "The small-particle pipeline alone (large particles removed): gpu "
                                                 "against reference, and each kernel's time");
  options.text("--scene", scene_path, "the scene", "FILE")
      .count("--steps", steps, "timed steps", 1)
      .count("--warmup", warmup, "steps before timing", 0)
      .device(device)
      .text("--csv", csv, "also write the results as CSV", "FILE")
      .parse(argc, argv);
  try {
    // Opened before the first run, written whole at the end.
    std::optional<OutputFile> csv_file;
    if (!csv.empty()) csv_file.emplace(csv);
    Scene scene = load_scene(scene_path);
    scene.large.clear();  // the small-particle pipeline alone
    std::printf("scene %s: %zu small particles, %d timed steps after %d warm-up steps\n", scene_path.c_str(),
                scene.small.size(), steps, warmup);
    const bench::Measurement gpu = bench::measure(scene, {Mode::gpu, device}, warmup, steps);
    const bench::Measurement ref = bench::measure(scene, {Mode::reference, device}, warmup, steps);
    std::printf("%-90s %10s %10s %10s %16s\n", "mode", "median ms", "p10 ms", "p90 ms", "particle-steps/s");
    for (const bench::Measurement& m : {gpu, ref})
      std::printf("%-90s %10.3f %10.3f %10.3f %16.3e\n", m.name.c_str(), m.ms.median, m.ms.p10, m.ms.p90,
                  m.particle_steps_per_s);
    std::printf("ratio reference / gpu (median ms): %.2f\n", ref.ms.median / gpu.ms.median);
    print_kernel_breakdown(scene, device, warmup, steps);
    if (csv_file) {
      std::ostringstream out;
      out << "mode,median_ms,p10_ms,p90_ms,particle_steps_per_s\n";
      for (const bench::Measurement& m : {gpu, ref})
        out << m.name << "," << m.ms.median << "," << m.ms.p10 << "," << m.ms.p90 << "," << m.particle_steps_per_s << "\n";
      csv_file->write(out.str());
      csv_file->commit();
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_small_pipeline: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
