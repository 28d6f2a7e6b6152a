// Run outputs: the particle CSV and the JSON report.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "hetsim/simulation.h"

namespace hetsim {

struct Percentiles {
  double median = 0.0, p10 = 0.0, p90 = 0.0;
};
Percentiles percentiles(std::vector<double> samples);

// group,id,x,y,vx,vy,radius; small then large, each in id order. Floats are
// written with 9 significant digits, enough to read back the same bits.
void write_particles_csv(const std::string& path, Simulation& sim);

struct RunSummary {
  // Wall-clock ms of each phase, per step (host/step_profile.h).
  std::array<std::vector<double>, kPhaseCount> phase_ms;
  void add_phases(const StepProfile& profile);
  std::string scene_path;
  long long steps = 0;
  std::vector<double> step_ms;
  std::string status = "ok";  // "ok" or "blow_up"
  std::string error;          // the blow-up message
  long long outside_first_step = -1;
  OutsideReport outside_max;  // largest counts seen during the run
};
void write_report_json(const std::string& path, Simulation& sim, const RunSummary& summary);

}  // namespace hetsim
