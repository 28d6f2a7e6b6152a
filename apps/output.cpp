#include "apps/output.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

namespace hetsim {
namespace {

// DurationHistogram's bins: [kLowestMs * kBinRatio^(i-1), kLowestMs *
// kBinRatio^i) is bin i; bin 0 holds what is below kLowestMs (0 included),
// the last one what is above kHighestMs.
constexpr double kLowestMs = 1e-4, kHighestMs = 1e6, kBinRatio = 1.01;
const double kLogBinRatio = std::log(kBinRatio);
const std::size_t kBinCount = 2 + std::size_t(std::ceil(std::log(kHighestMs / kLowestMs) / kLogBinRatio));

}  // namespace

DurationHistogram::DurationHistogram() : bins_(kBinCount, 0) {}

void DurationHistogram::add(double ms) {
  min_ = count_ == 0 ? ms : std::min(min_, ms);
  max_ = count_ == 0 ? ms : std::max(max_, ms);
  ++count_;
  sum_ += ms;
  std::size_t bin = 0;
  if (ms >= kLowestMs) {  // false for NaN too
    const double index = std::floor(std::log(ms / kLowestMs) / kLogBinRatio);
    bin = 1 + std::size_t(std::min(index, double(kBinCount - 2)));
  }
  ++bins_[bin];
}

double DurationHistogram::quantile(double q) const {
  if (count_ == 0) return 0.0;
  const auto rank = std::uint64_t(std::clamp(q, 0.0, 1.0) * double(count_ - 1));
  if (rank == 0) return min_;
  if (rank == count_ - 1) return max_;
  std::uint64_t seen = 0;
  std::size_t bin = 0;
  while (seen + bins_[bin] <= rank) seen += bins_[bin++];
  if (bin == 0) return min_;
  if (bin == kBinCount - 1) return max_;
  return std::clamp(kLowestMs * std::exp((double(bin) - 0.5) * kLogBinRatio), min_, max_);
}

Percentiles percentiles(std::vector<double> samples) {
  Percentiles p;
  if (samples.empty()) return p;
  std::sort(samples.begin(), samples.end());
  auto at = [&](double q) {
    const double pos = q * double(samples.size() - 1);
    const std::size_t lo = std::size_t(pos);
    const std::size_t hi = std::min(lo + 1, samples.size() - 1);
    return samples[lo] + (samples[hi] - samples[lo]) * (pos - double(lo));
  };
  p.median = at(0.5);
  p.p10 = at(0.1);
  p.p90 = at(0.9);
  return p;
}

void write_particles_csv(OutputFile& out, Simulation& sim) {
  out.write("group,id,x,y,vx,vy,radius,angle,angular_velocity\n");
  char line[256];
  for (const ParticleRecord& p : sim.particles()) {
    std::snprintf(line, sizeof line, "%s,%d,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", group_name(p.group), p.id,
                  double(p.x), double(p.y), double(p.vx), double(p.vy), double(p.radius), double(p.angle),
                  double(p.angular_velocity));
    out.write(line);
  }
}

void RunSummary::add_phases(const StepProfile& profile) {
  for (std::size_t k = 0; k < kPhaseCount; ++k) phase_ms[k].add(profile.ms[k]);
}

bool RunSummary::record_step(double ms, const Simulation& sim) {
  step_ms.add(ms);
  steps = sim.steps_taken();
  add_phases(sim.last_profile());
  const OutsideReport outside = sim.outside();
  outside_max.small_count = std::max(outside_max.small_count, outside.small_count);
  outside_max.large_count = std::max(outside_max.large_count, outside.large_count);
  if ((outside.small_count == 0 && outside.large_count == 0) || outside_first_step >= 0) return false;
  outside_first_step = sim.steps_taken() - 1;
  return true;
}

void write_report_json(OutputFile& out, Simulation& sim, const RunSummary& summary) {
  const Percentiles ms = summary.step_ms.percentiles();
  const std::array<double, 2> momentum = sim.momentum();
  nlohmann::ordered_json report = {
      {"scene", summary.scene_path},
      {"mode", mode_name(sim.mode())},
      {"backend", sim.description()},
      {"status", summary.status},
      {"steps", summary.steps},
      {"dt", sim.physics().dt},
      {"dt_limit", sim.physics().dt_limit},
      {"time", sim.time()},
      {"small_count", sim.scene().small.size()},
      {"large_count", sim.scene().large.size()},
      {"step_ms", {{"median", ms.median}, {"p10", ms.p10}, {"p90", ms.p90}}},
      {"neighbour_list_builds", sim.neighbour_list_builds()},
      {"large_list_builds", sim.large_list_builds()},
      {"kinetic_energy", sim.kinetic_energy()},
      {"rotational_energy", sim.rotational_energy()},
      {"momentum", {momentum[0], momentum[1]}},
      {"outside_domain",
       {{"first_step", summary.outside_first_step},
        {"max_small", summary.outside_max.small_count},
        {"max_large", summary.outside_max.large_count}}},
  };
  // What a user waits for: wall seconds of stepping per simulated second.
  const double stepping_ms = summary.step_ms.sum();
  if (summary.steps > 0)
    report["wall_s_per_simulated_s"] = stepping_ms * 1e-3 / (double(summary.steps) * double(sim.physics().dt));
  const std::vector<float> density = sim.fluid_relative_density();
  if (!density.empty()) {
    // The free surface reads below rest (the kernel reaches out of the
    // liquid), so the compression is the error a solver answers for.
    double sum = 0.0, deviation = 0.0, compression = 0.0;
    float lo = density.front(), hi = density.front();
    for (float d : density) {
      sum += d;
      deviation += std::abs(double(d) - 1.0);
      compression += std::max(double(d) - 1.0, 0.0);
      lo = std::min(lo, d);
      hi = std::max(hi, d);
    }
    const double n = double(density.size());
    report["fluid"] = {{"relative_density",
                        {{"mean", sum / n}, {"mean_abs_deviation", deviation / n},
                         {"mean_compression", compression / n}, {"min", lo}, {"max", hi}}}};
  }
  if (!summary.error.empty()) report["error"] = summary.error;
  // Every phase, in every mode (0 where a mode has no such work): the
  // median over the steps.
  nlohmann::ordered_json phases = nlohmann::ordered_json::object();
  for (const auto& [phase, name] : EnumNames<Phase>::table)
    phases[name] = summary.phase_ms[std::size_t(phase)].quantile(0.5);
  report["phase_ms"] = phases;
  out.write(report.dump(2) + "\n");
}

}  // namespace hetsim
